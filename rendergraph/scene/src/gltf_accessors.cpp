// glTF accessors: buffer views and their bounds, sparse substitution, index buffers, and the
// vertex data of one primitive read through them.

#include <cmath>
#include <cstring>

#include "gltf_importer.h"

namespace guidegraph {
namespace {

float componentToFloat(const unsigned char* p, int componentType, bool normalized) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, sizeof f);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      float v = *p;
      return normalized ? v / 255.0f : v;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      float v = static_cast<float>(static_cast<int8_t>(*p));
      return normalized ? std::max(v / 127.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t u;
      std::memcpy(&u, p, sizeof u);
      return normalized ? u / 65535.0f : static_cast<float>(u);
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t s;
      std::memcpy(&s, p, sizeof s);
      return normalized ? std::max(s / 32767.0f, -1.0f) : static_cast<float>(s);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t u;
      std::memcpy(&u, p, sizeof u);
      return static_cast<float>(u);
    }
  }
  return 0.0f;
}

uint32_t componentToIndex(const unsigned char* p, int componentType) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return *p;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t u;
      std::memcpy(&u, p, sizeof u);
      return u;
    }
    default: {
      uint32_t u;
      std::memcpy(&u, p, sizeof u);
      return u;
    }
  }
}

}  // namespace

namespace detail {

GltfImporter::AccessorView GltfImporter::viewOf(int bufferViewIndex, size_t byteOffset,
                                                size_t count, size_t elementSize, size_t byteStride,
                                                const std::string& where) const {
  AccessorView view;
  view.count = count;
  if (count > kMaxAccessorCount)
    fail(where, std::to_string(count) + " elements, more than the " +
                    std::to_string(kMaxAccessorCount) + " an accessor may have");
  if (bufferViewIndex < 0) return view;
  if (bufferViewIndex >= static_cast<int>(model_.bufferViews.size()))
    fail(where, "buffer view " + std::to_string(bufferViewIndex) + " does not exist");
  const tinygltf::BufferView& bv = model_.bufferViews[bufferViewIndex];
  if (bv.buffer < 0 || bv.buffer >= static_cast<int>(model_.buffers.size()))
    fail(where, "buffer " + std::to_string(bv.buffer) + " does not exist");
  const tinygltf::Buffer& buffer = model_.buffers[bv.buffer];
  if (bv.byteLength > buffer.data.size() || bv.byteOffset > buffer.data.size() - bv.byteLength)
    fail(where, "buffer view " + std::to_string(bufferViewIndex) + " runs past the end of buffer " +
                    std::to_string(bv.buffer) + " (" + std::to_string(buffer.data.size()) +
                    " bytes loaded)");
  view.stride = byteStride != 0 ? byteStride : elementSize;
  // Compared without overflow: byteOffset and count come from the file.
  bool fits =
      count == 0 || (byteOffset <= bv.byteLength && elementSize <= bv.byteLength - byteOffset &&
                     (count - 1) <= (bv.byteLength - byteOffset - elementSize) / view.stride);
  if (!fits)
    fail(where, "data runs past the end of buffer view " + std::to_string(bufferViewIndex));
  view.data = buffer.data.data() + bv.byteOffset + byteOffset;
  return view;
}

const tinygltf::Accessor& GltfImporter::accessor(int index, const std::string& where) const {
  if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
    fail(where, "accessor " + std::to_string(index) + " does not exist");
  return model_.accessors[index];
}

// Reads a float-vector accessor (VEC2/3/4 of float or normalized integers), applying sparse
// substitution, and rejects NaN / Inf so they cannot poison the BVH or the light sampler.
template <int N>
std::vector<glm::vec<N, float>> GltfImporter::readVectors(int index,
                                                          const std::string& what) const {
  const tinygltf::Accessor& acc = accessor(index, what);
  std::string where = "accessors[" + std::to_string(index) + "] (" + what + ")";
  if (tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type)) != N)
    fail(where, "expected VEC" + std::to_string(N));
  int componentSize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(acc.componentType));
  if (componentSize <= 0 || acc.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE)
    fail(where, "unsupported component type " + std::to_string(acc.componentType));
  size_t elementSize = static_cast<size_t>(componentSize) * N;
  size_t stride = 0;
  if (acc.bufferView >= 0 && acc.bufferView < static_cast<int>(model_.bufferViews.size()))
    stride = model_.bufferViews[acc.bufferView].byteStride;
  AccessorView view = viewOf(acc.bufferView, acc.byteOffset, acc.count, elementSize, stride, where);

  std::vector<glm::vec<N, float>> out(acc.count, glm::vec<N, float>(0.0f));
  auto decode = [&](const unsigned char* p) {
    glm::vec<N, float> v;
    for (int c = 0; c < N; ++c)
      v[c] = componentToFloat(p + c * componentSize, acc.componentType, acc.normalized);
    return v;
  };
  if (view.data)
    for (size_t i = 0; i < acc.count; ++i) out[i] = decode(view.data + i * view.stride);
  if (acc.sparse.isSparse) applySparse(acc, where, elementSize, decode, out);

  for (size_t i = 0; i < out.size(); ++i) {
    for (int c = 0; c < N; ++c) {
      if (!std::isfinite(out[i][c]))
        fail(where, "non-finite value (NaN or Inf) in element " + std::to_string(i));
    }
  }
  return out;
}

template <typename Decode, typename Vec>
void GltfImporter::applySparse(const tinygltf::Accessor& acc, const std::string& where,
                               size_t elementSize, Decode&& decode, std::vector<Vec>& out) const {
  auto count = static_cast<size_t>(acc.sparse.count);
  int indexType = acc.sparse.indices.componentType;
  int indexSize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(indexType));
  if (indexSize <= 0) fail(where + " sparse.indices", "unsupported component type");
  AccessorView indices = viewOf(acc.sparse.indices.bufferView, acc.sparse.indices.byteOffset, count,
                                indexSize, 0, where + " sparse.indices");
  AccessorView values = viewOf(acc.sparse.values.bufferView, acc.sparse.values.byteOffset, count,
                               elementSize, 0, where + " sparse.values");
  if (!indices.data || !values.data) fail(where, "sparse accessor without buffer views");
  for (size_t i = 0; i < count; ++i) {
    uint32_t target = componentToIndex(indices.data + i * indices.stride, indexType);
    if (target >= out.size())
      fail(where, "sparse index " + std::to_string(target) + " out of range");
    out[target] = decode(values.data + i * values.stride);
  }
}

std::vector<uint32_t> GltfImporter::readIndices(int index, const std::string& primWhere) const {
  const tinygltf::Accessor& acc = accessor(index, primWhere + ".indices");
  std::string where = "accessors[" + std::to_string(index) + "] (" + primWhere + " indices)";
  if (acc.type != TINYGLTF_TYPE_SCALAR) fail(where, "expected SCALAR indices");
  int ct = acc.componentType;
  if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    fail(where, "expected unsigned byte, short or int indices");
  if (acc.sparse.isSparse) fail(where, "sparse index accessors are not supported");
  auto size = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(ct)));
  size_t stride = 0;
  if (acc.bufferView >= 0 && acc.bufferView < static_cast<int>(model_.bufferViews.size()))
    stride = model_.bufferViews[acc.bufferView].byteStride;
  AccessorView view = viewOf(acc.bufferView, acc.byteOffset, acc.count, size, stride, where);
  if (!view.data) fail(where, "index accessor without buffer view");
  std::vector<uint32_t> out(acc.count);
  for (size_t i = 0; i < acc.count; ++i) out[i] = componentToIndex(view.data + i * view.stride, ct);
  return out;
}

PrimitiveData GltfImporter::readPrimitive(const tinygltf::Primitive& prim,
                                          const std::string& where) const {
  PrimitiveData d;
  auto attribute = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  d.positions = readVectors<3>(attribute("POSITION"), where + " POSITION");
  size_t n = d.positions.size();
  auto checkCount = [&](size_t count, const char* name) {
    if (count != n)
      fail(where, std::string(name) + " has " + std::to_string(count) + " elements, POSITION " +
                      std::to_string(n));
  };
  if (int a = attribute("NORMAL"); a >= 0) {
    d.normals = readVectors<3>(a, where + " NORMAL");
    checkCount(d.normals.size(), "NORMAL");
  }
  if (int a = attribute("TEXCOORD_0"); a >= 0) {
    d.uvs = readVectors<2>(a, where + " TEXCOORD_0");
    checkCount(d.uvs.size(), "TEXCOORD_0");
  }
  if (int a = attribute("TANGENT"); a >= 0) {
    d.tangents = readVectors<4>(a, where + " TANGENT");
    checkCount(d.tangents.size(), "TANGENT");
  }
  if (prim.indices >= 0) {
    d.indices = readIndices(prim.indices, where);
  } else {
    d.indices.resize(n);
    for (size_t i = 0; i < n; ++i) d.indices[i] = static_cast<uint32_t>(i);
  }
  if (d.indices.size() % 3 != 0)
    fail(where,
         "triangle list has " + std::to_string(d.indices.size()) + " indices, not a multiple of 3");
  for (size_t i = 0; i < d.indices.size(); ++i) {
    if (d.indices[i] >= n)
      fail("accessors[" + std::to_string(prim.indices) + "]",
           "index " + std::to_string(d.indices[i]) + " at element " + std::to_string(i) +
               " is out of range (" + std::to_string(n) + " vertices)");
  }
  return d;
}

}  // namespace detail
}  // namespace guidegraph
