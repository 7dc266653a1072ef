// Decoding of EXT_meshopt_compression and KHR_draco_mesh_compression (see gltf_compression.h).
//
// Everything the decoders are told comes from an untrusted file: each size is checked against
// the bytes really present, and against the accessor limit, before anything is allocated.

#include "gltf_compression.h"

#include <draco/compression/decode.h>
#include <meshoptimizer.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "guidegraph/error.h"
#include "internal.h"

namespace guidegraph::detail {
namespace {

using Json = nlohmann::json;

constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kDraco = "KHR_draco_mesh_compression";

// meshopt's codecs cannot expand data more than about 64 times (two header bits per 16 zero
// bytes); a claimed decoded size beyond this multiple of the compressed bytes is a lie that
// would only make us allocate.
constexpr size_t kMaxMeshoptExpansion = 256;

[[noreturn]] void fail(const std::string& label, const std::string& where,
                       const std::string& what) {
  throw Error(label + ": " + where + ": " + what);
}

// A non-negative integer field of an extension object; `fallback` when absent and optional.
size_t sizeField(const tinygltf::Value& object, const char* key, const std::string& label,
                 const std::string& where, std::optional<size_t> fallback = std::nullopt) {
  if (!object.Has(key)) {
    if (fallback) return *fallback;
    fail(label, where + "." + key, "missing (expected a non-negative integer)");
  }
  const tinygltf::Value& v = object.Get(key);
  double d = v.IsNumber() ? v.GetNumberAsDouble() : -1.0;
  // 2^53: every integer below it is exact in a double, and far above any real size.
  if (!(d >= 0.0) || d != std::floor(d) || d > 9007199254740992.0)
    fail(label, where + "." + key, "expected a non-negative integer");
  return static_cast<size_t>(d);
}

// Bytes [offset, offset + length) of a buffer, checked without overflow.
const unsigned char* bufferRange(const tinygltf::Model& model, size_t bufferIndex, size_t offset,
                                 size_t length, const std::string& label,
                                 const std::string& where) {
  if (bufferIndex >= model.buffers.size())
    fail(label, where + ".buffer", "buffer " + std::to_string(bufferIndex) + " does not exist");
  const std::vector<unsigned char>& data = model.buffers[bufferIndex].data;
  if (length > data.size() || offset > data.size() - length)
    fail(label, where,
         "bytes " + std::to_string(offset) + "+" + std::to_string(length) +
             " run past the end of buffer " + std::to_string(bufferIndex) + " (" +
             std::to_string(data.size()) + " bytes loaded)");
  return data.data() + offset;
}

// Adds a buffer holding `bytes` and a tightly packed view of all of it; returns the view.
int addDecodedView(tinygltf::Model& model, std::vector<unsigned char> bytes, size_t byteStride,
                   const std::string& name) {
  tinygltf::Buffer buffer;
  buffer.name = name;
  buffer.data = std::move(bytes);
  tinygltf::BufferView view;
  view.name = name;
  view.buffer = static_cast<int>(model.buffers.size());
  view.byteOffset = 0;
  view.byteLength = buffer.data.size();
  view.byteStride = byteStride;
  model.buffers.push_back(std::move(buffer));
  model.bufferViews.push_back(std::move(view));
  return static_cast<int>(model.bufferViews.size() - 1);
}

// --- EXT_meshopt_compression ------------------------------------------------------------------

void decodeMeshoptView(tinygltf::Model& model, size_t viewIndex, const std::string& label) {
  const std::string where =
      "bufferViews[" + std::to_string(viewIndex) + "].extensions." + std::string(kMeshopt);
  const tinygltf::Value& ext = model.bufferViews[viewIndex].extensions.at(kMeshopt);
  if (!ext.IsObject()) fail(label, where, "expected an object");

  size_t buffer = sizeField(ext, "buffer", label, where);
  size_t byteOffset = sizeField(ext, "byteOffset", label, where, 0);
  size_t byteLength = sizeField(ext, "byteLength", label, where);
  size_t byteStride = sizeField(ext, "byteStride", label, where);
  size_t count = sizeField(ext, "count", label, where);
  const tinygltf::Value& modeValue = ext.Get("mode");
  const tinygltf::Value& filterValue = ext.Get("filter");
  std::string mode = modeValue.IsString() ? modeValue.Get<std::string>() : "";
  std::string filter = filterValue.IsString() ? filterValue.Get<std::string>() : "NONE";
  if (ext.Has("filter") && !filterValue.IsString())
    fail(label, where + ".filter", "expected a string (NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL)");

  if (mode == "ATTRIBUTES") {
    // meshopt's vertex codec handles 4..256 byte vertices in 4-byte lanes.
    if (byteStride == 0 || byteStride > 256 || byteStride % 4 != 0)
      fail(label, where + ".byteStride",
           std::to_string(byteStride) +
               " is not allowed for ATTRIBUTES (expected a multiple of 4, at most 256)");
  } else if (mode == "TRIANGLES" || mode == "INDICES") {
    if (byteStride != 2 && byteStride != 4)
      fail(label, where + ".byteStride",
           std::to_string(byteStride) + " is not allowed for " + mode + " (expected 2 or 4)");
    if (mode == "TRIANGLES" && count % 3 != 0)
      fail(label, where + ".count",
           std::to_string(count) + " indices for TRIANGLES (expected a multiple of 3)");
  } else {
    fail(label, where + ".mode",
         "expected \"ATTRIBUTES\", \"TRIANGLES\" or \"INDICES\", got " +
             (modeValue.IsString() ? "\"" + mode + "\"" : std::string("no string")));
  }
  if (filter != "NONE") {
    if (mode != "ATTRIBUTES")
      fail(label, where + ".filter", "filter " + filter + " is only allowed with ATTRIBUTES");
    bool strideFits = filter == "OCTAHEDRAL"    ? byteStride == 4 || byteStride == 8
                      : filter == "QUATERNION"  ? byteStride == 8
                      : filter == "EXPONENTIAL" ? byteStride % 4 == 0
                                                : false;
    if (filter != "OCTAHEDRAL" && filter != "QUATERNION" && filter != "EXPONENTIAL")
      fail(
          label, where + ".filter",
          "unknown filter \"" + filter + "\" (expected NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL)");
    if (!strideFits)
      fail(label, where + ".byteStride",
           std::to_string(byteStride) + " does not fit filter " + filter +
               " (OCTAHEDRAL: 4 or 8, QUATERNION: 8, EXPONENTIAL: a multiple of 4)");
  }
  if (count > kMaxAccessorCount)
    fail(label, where + ".count",
         std::to_string(count) + " elements, more than the " + std::to_string(kMaxAccessorCount) +
             " an accessor may have");

  const unsigned char* source = bufferRange(model, buffer, byteOffset, byteLength, label, where);
  size_t decodedSize = count * byteStride;  // no overflow: count <= 2^28, stride <= 256
  if (decodedSize / kMaxMeshoptExpansion > byteLength)
    fail(label, where,
         std::to_string(count) + " elements of " + std::to_string(byteStride) + " bytes from " +
             std::to_string(byteLength) +
             " compressed bytes: more than meshopt can encode in so few bytes");

  std::vector<unsigned char> decoded(decodedSize);
  int status = 0;
  if (mode == "ATTRIBUTES")
    status = meshopt_decodeVertexBuffer(decoded.data(), count, byteStride, source, byteLength);
  else if (mode == "TRIANGLES")
    status = meshopt_decodeIndexBuffer(decoded.data(), count, byteStride, source, byteLength);
  else
    status = meshopt_decodeIndexSequence(decoded.data(), count, byteStride, source, byteLength);
  if (status != 0)
    fail(label, where,
         "malformed " + mode + " data: meshopt could not decode it (error " +
             std::to_string(status) + ")");

  if (filter == "OCTAHEDRAL")
    meshopt_decodeFilterOct(decoded.data(), count, byteStride);
  else if (filter == "QUATERNION")
    meshopt_decodeFilterQuat(decoded.data(), count, byteStride);
  else if (filter == "EXPONENTIAL")
    meshopt_decodeFilterExp(decoded.data(), count, byteStride);

  // The view keeps its index (accessors point at it) but now covers the decoded bytes.
  tinygltf::Buffer plain;
  plain.name = "decoded " + where;
  plain.data = std::move(decoded);
  model.buffers.push_back(std::move(plain));
  tinygltf::BufferView& view = model.bufferViews[viewIndex];
  view.buffer = static_cast<int>(model.buffers.size() - 1);
  view.byteOffset = 0;
  view.byteLength = decodedSize;
  if (mode == "ATTRIBUTES") view.byteStride = byteStride;
  view.extensions.erase(kMeshopt);
}

// --- KHR_draco_mesh_compression ---------------------------------------------------------------

template <typename T>
std::vector<unsigned char> convertDracoAttribute(const draco::PointAttribute& attribute,
                                                 size_t pointCount, int components,
                                                 const std::string& label,
                                                 const std::string& where) {
  std::vector<unsigned char> bytes(pointCount * components * sizeof(T));
  std::vector<T> value(static_cast<size_t>(components));
  for (size_t i = 0; i < pointCount; ++i) {
    draco::AttributeValueIndex index =
        attribute.mapped_index(draco::PointIndex(static_cast<uint32_t>(i)));
    if (index.value() >= attribute.size() ||
        !attribute.ConvertValue<T>(index, static_cast<int8_t>(components), value.data()))
      fail(label, where, "point " + std::to_string(i) + " has no decodable value");
    std::memcpy(bytes.data() + i * components * sizeof(T), value.data(), components * sizeof(T));
  }
  return bytes;
}

std::vector<unsigned char> dracoAttributeBytes(const draco::PointAttribute& attribute,
                                               size_t pointCount, int components, int componentType,
                                               const std::string& label, const std::string& where) {
  switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return convertDracoAttribute<float>(attribute, pointCount, components, label, where);
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return convertDracoAttribute<int8_t>(attribute, pointCount, components, label, where);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return convertDracoAttribute<uint8_t>(attribute, pointCount, components, label, where);
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return convertDracoAttribute<int16_t>(attribute, pointCount, components, label, where);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return convertDracoAttribute<uint16_t>(attribute, pointCount, components, label, where);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return convertDracoAttribute<uint32_t>(attribute, pointCount, components, label, where);
    default:
      fail(label, where, "unsupported component type " + std::to_string(componentType));
  }
}

tinygltf::Accessor& accessorAt(tinygltf::Model& model, int index, const std::string& label,
                               const std::string& where) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    fail(label, where, "accessor " + std::to_string(index) + " does not exist");
  return model.accessors[static_cast<size_t>(index)];
}

void decodeDracoPrimitive(tinygltf::Model& model, tinygltf::Primitive& prim,
                          const std::string& primWhere, const std::string& label) {
  const std::string where = primWhere + ".extensions." + std::string(kDraco);
  const tinygltf::Value& ext = prim.extensions.at(kDraco);
  if (!ext.IsObject()) fail(label, where, "expected an object");
  size_t viewIndex = sizeField(ext, "bufferView", label, where);
  const tinygltf::Value& attributes = ext.Get("attributes");
  if (!attributes.IsObject())
    fail(label, where + ".attributes", "expected an object of attribute name: Draco id");
  if (viewIndex >= model.bufferViews.size())
    fail(label, where + ".bufferView",
         "buffer view " + std::to_string(viewIndex) + " does not exist");
  const tinygltf::BufferView& view = model.bufferViews[viewIndex];
  const unsigned char* bytes =
      bufferRange(model, static_cast<size_t>(std::max(view.buffer, 0)), view.byteOffset,
                  view.byteLength, label, "bufferViews[" + std::to_string(viewIndex) + "]");

  draco::DecoderBuffer input;
  input.Init(reinterpret_cast<const char*>(bytes), view.byteLength);
  draco::Decoder decoder;
  auto decodedOr = decoder.DecodeMeshFromBuffer(&input);
  if (!decodedOr.ok())
    fail(label, where,
         "malformed Draco data in buffer view " + std::to_string(viewIndex) + ": " +
             decodedOr.status().error_msg_string());
  std::unique_ptr<draco::Mesh> mesh = std::move(decodedOr).value();
  const size_t pointCount = mesh->num_points();
  const size_t faceCount = mesh->num_faces();
  if (pointCount > kMaxAccessorCount || faceCount > kMaxAccessorCount / 3)
    fail(label, where,
         "Draco mesh of " + std::to_string(pointCount) + " points and " +
             std::to_string(faceCount) + " triangles is over the accessor limit");

  // Indices: always 32-bit after decoding, whatever the accessor declared.
  std::vector<unsigned char> indexBytes(faceCount * 3 * sizeof(uint32_t));
  for (size_t f = 0; f < faceCount; ++f) {
    const draco::Mesh::Face& face = mesh->face(draco::FaceIndex(static_cast<uint32_t>(f)));
    for (int c = 0; c < 3; ++c) {
      uint32_t index = face[c].value();
      std::memcpy(indexBytes.data() + (3 * f + c) * sizeof(uint32_t), &index, sizeof index);
    }
  }
  if (prim.indices >= 0) {
    tinygltf::Accessor& indices = accessorAt(model, prim.indices, label, primWhere + ".indices");
    if (indices.count != faceCount * 3)
      fail(label, "accessors[" + std::to_string(prim.indices) + "].count",
           std::to_string(indices.count) + " indices, the Draco mesh has " +
               std::to_string(faceCount * 3) + " (expected equal counts)");
  } else {
    tinygltf::Accessor indices;
    indices.type = TINYGLTF_TYPE_SCALAR;
    indices.count = faceCount * 3;
    model.accessors.push_back(indices);
    prim.indices = static_cast<int>(model.accessors.size() - 1);
  }
  tinygltf::Accessor& indices = model.accessors[static_cast<size_t>(prim.indices)];
  indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  indices.byteOffset = 0;
  indices.bufferView = addDecodedView(model, std::move(indexBytes), 0, "draco " + where);

  for (const std::string& name : attributes.Keys()) {
    const std::string attributeWhere = where + ".attributes." + name;
    const tinygltf::Value& id = attributes.Get(name);
    if (!id.IsInt() || id.GetNumberAsInt() < 0)
      fail(label, attributeWhere, "expected a non-negative Draco attribute id");
    auto accessorIt = prim.attributes.find(name);
    if (accessorIt == prim.attributes.end())
      fail(label, attributeWhere,
           "the primitive has no accessor for " + name + " (expected one in its attributes)");
    const draco::PointAttribute* attribute =
        mesh->GetAttributeByUniqueId(static_cast<uint32_t>(id.GetNumberAsInt()));
    if (!attribute)
      fail(label, attributeWhere,
           "the Draco mesh has no attribute with id " + std::to_string(id.GetNumberAsInt()));
    tinygltf::Accessor& accessor = accessorAt(model, accessorIt->second, label, attributeWhere);
    int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type));
    if (components <= 0 || components > 4 || attribute->num_components() != components)
      fail(label, attributeWhere,
           "the Draco attribute has " + std::to_string(attribute->num_components()) +
               " components, accessor " + std::to_string(accessorIt->second) + " expects " +
               std::to_string(components));
    if (accessor.count != pointCount)
      fail(label, "accessors[" + std::to_string(accessorIt->second) + "].count",
           std::to_string(accessor.count) + " elements, the Draco mesh has " +
               std::to_string(pointCount) + " points (expected equal counts)");
    std::vector<unsigned char> values = dracoAttributeBytes(
        *attribute, pointCount, components, accessor.componentType, label, attributeWhere);
    accessor.byteOffset = 0;
    accessor.bufferView = addDecodedView(model, std::move(values), 0, "draco " + attributeWhere);
  }
  prim.extensions.erase(kDraco);
}

bool isDataLessFallback(const Json& buffer) {
  if (!buffer.is_object() || buffer.contains("uri")) return false;
  auto ext = buffer.find("extensions");
  if (ext == buffer.end() || !ext->is_object()) return false;
  auto meshopt = ext->find(kMeshopt);
  if (meshopt == ext->end() || !meshopt->is_object()) return false;
  auto fallback = meshopt->find("fallback");
  return fallback != meshopt->end() && fallback->is_boolean() && fallback->get<bool>();
}

// Draco primitives' index accessors have no buffer view of their own (the data is in the
// extension's); tinygltf refuses that ("accessor[i] invalid bufferView").
bool isDracoIndicesWithoutView(const Json& doc, const Json& prim, size_t* accessorIndex) {
  auto ext = prim.find("extensions");
  if (ext == prim.end() || !ext->is_object()) return false;
  auto draco = ext->find(kDraco);
  if (draco == ext->end() || !draco->is_object()) return false;
  auto view = draco->find("bufferView");
  auto indices = prim.find("indices");
  if (view == draco->end() || !view->is_number_unsigned() || indices == prim.end() ||
      !indices->is_number_unsigned())
    return false;
  auto accessors = doc.find("accessors");
  size_t a = indices->get<size_t>();
  if (accessors == doc.end() || !accessors->is_array() || a >= accessors->size()) return false;
  const Json& accessor = (*accessors)[a];
  *accessorIndex = a;
  return accessor.is_object() && !accessor.contains("bufferView");
}

}  // namespace

std::optional<Json> prepareForTinygltf(const Json& doc) {
  Json patched = doc;
  bool changed = false;
  if (auto buffers = patched.find("buffers"); buffers != patched.end() && buffers->is_array()) {
    for (Json& b : *buffers) {
      if (!isDataLessFallback(b)) continue;
      b["byteLength"] = 1;
      b["uri"] = "data:application/octet-stream;base64,AA==";
      changed = true;
    }
  }
  if (auto meshes = patched.find("meshes"); meshes != patched.end() && meshes->is_array()) {
    for (const Json& mesh : *meshes) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array())
        continue;
      for (const Json& prim : mesh["primitives"]) {
        size_t accessor = 0;
        if (!prim.is_object() || !isDracoIndicesWithoutView(patched, prim, &accessor)) continue;
        // A stand-in: the decoded indices replace it before anything reads it.
        patched["accessors"][accessor]["bufferView"] = prim["extensions"][kDraco]["bufferView"];
        changed = true;
      }
    }
  }
  if (!changed) return std::nullopt;
  return patched;
}

void decodeMeshoptBufferViews(tinygltf::Model& model, const std::string& label) {
  for (size_t i = 0; i < model.bufferViews.size(); ++i)
    if (model.bufferViews[i].extensions.count(kMeshopt)) decodeMeshoptView(model, i, label);
}

void decodeDracoPrimitives(tinygltf::Model& model, const std::string& label) {
  for (size_t m = 0; m < model.meshes.size(); ++m) {
    for (size_t p = 0; p < model.meshes[m].primitives.size(); ++p) {
      tinygltf::Primitive& prim = model.meshes[m].primitives[p];
      if (!prim.extensions.count(kDraco)) continue;
      decodeDracoPrimitive(
          model, prim, "meshes[" + std::to_string(m) + "].primitives[" + std::to_string(p) + "]",
          label);
    }
  }
}

}  // namespace guidegraph::detail
