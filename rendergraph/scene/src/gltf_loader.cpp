// glTF 2.0 import: tinygltf parses the file, this code validates it and flattens the node
// hierarchy into world-space vertex and triangle arrays. Accessors are read in
// gltf_accessors.cpp, materials and textures in gltf_materials.cpp (see gltf_importer.h).

#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <iterator>
#include <map>
#include <set>

#include "../../src/json_text.h"  // the core's strict JSON reading
#include "gltf_compression.h"
#include "gltf_importer.h"
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {
namespace {

using Json = nlohmann::json;

// Elements of an accessor without a buffer view (zeros, maybe sparse) are allocated from the
// claimed count alone, so that count is bounded; with a buffer view its bytes bound it.
constexpr size_t kMaxAccessorCount = detail::kMaxAccessorCount;

// Extensions this loader reads in full: a file may require them.
const std::set<std::string> kSupportedExtensions = {
    "EXT_meshopt_compression", "KHR_draco_mesh_compression", "KHR_lights_punctual",
    "KHR_materials_emissive_strength", "KHR_materials_pbrSpecularGlossiness",
    "KHR_mesh_quantization", "KHR_texture_transform",
    // Glass (readGlass).
    "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"};

// Extensions read in part, with what is left out: a file that requires one is refused, one
// that only uses it loads with a warning saying what is ignored.
const std::map<std::string, std::string> kPartlySupportedExtensions = {
    {"KHR_materials_specular", "only specularFactor is read"}};

std::string joined(const std::set<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  return s;
}

// tinygltf image callback that keeps the encoded bytes: decoding happens afterwards with
// OpenImageIO, where failures can be reported with file and image index.
bool keepEncodedImage(tinygltf::Image* image, const int /*imageIndex*/, std::string* /*err*/,
                      std::string* /*warn*/, int /*reqWidth*/, int /*reqHeight*/,
                      const unsigned char* bytes, int size, void* /*user*/) {
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

glm::mat4 localTransform(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) {
    glm::dmat4 m = glm::make_mat4(node.matrix.data());  // glTF matrices are column-major
    return glm::mat4(m);
  }
  glm::mat4 t(1.0f), r(1.0f), s(1.0f);
  if (node.translation.size() == 3)
    t = glm::translate(glm::mat4(1.0f), glm::vec3(glm::make_vec3(node.translation.data())));
  if (node.rotation.size() == 4) {
    // glTF stores quaternions as (x, y, z, w); glm's constructor takes (w, x, y, z).
    glm::quat q(static_cast<float>(node.rotation[3]), static_cast<float>(node.rotation[0]),
                static_cast<float>(node.rotation[1]), static_cast<float>(node.rotation[2]));
    r = glm::mat4_cast(glm::normalize(q));
  }
  if (node.scale.size() == 3)
    s = glm::scale(glm::mat4(1.0f), glm::vec3(glm::make_vec3(node.scale.data())));
  return t * r * s;
}

std::optional<LightType> toLightType(const std::string& type) {
  if (type == "point") return LightType::Point;
  if (type == "spot") return LightType::Spot;
  if (type == "directional") return LightType::Directional;
  return std::nullopt;
}

glm::vec3 transformPoint(const glm::mat4& m, const glm::vec3& p) {
  return glm::vec3(m * glm::vec4(p, 1.0f));
}

glm::vec3 transformDirection(const glm::mat4& m, const glm::vec3& d) {
  glm::vec3 v = glm::mat3(m) * d;
  float len = glm::length(v);
  return len > 0.0f ? v / len : d;
}

// Unit face normal of a counter-clockwise triangle; +Z for degenerate triangles, which no ray
// hits but which must still carry a valid normal.
glm::vec3 faceNormal(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& p2) {
  glm::vec3 n = glm::cross(p1 - p0, p2 - p0);
  float len = glm::length(n);
  return len > 0.0f && std::isfinite(len) ? n / len : glm::vec3(0.0f, 0.0f, 1.0f);
}

// Glossy-free grey, not glTF's default material (metallic = 1): geometry-only files such as
// Sponza are meant to render as diffuse until a scene description assigns materials.
Material defaultMaterial() {
  Material m;
  m.name = "default";
  m.baseColorFactor = glm::vec4(0.8f, 0.8f, 0.8f, 1.0f);
  m.metallicFactor = 0.0f;
  m.roughnessFactor = 1.0f;
  return m;
}

}  // namespace

namespace detail {

Scene GltfImporter::run() {
  checkExtensions();
  scene_.sourcePath = path_;
  scene_.gltfPath = path_;
  for (size_t i = 0; i < model_.materials.size(); ++i)
    scene_.materials.push_back(convertMaterial(model_.materials[i], static_cast<int>(i)));
  loadTextures();
  for (const SpecularGlossiness& sg : specularGlossiness_) convertSpecularGlossiness(sg);
  for (int root : rootNodes()) visitNode(root, glm::mat4(1.0f));
  if (!scene_.gltfCameras.empty()) scene_.camera = scene_.gltfCameras.front();
  return std::move(scene_);
}

// A required extension we cannot read would change what the file means: refuse it. An
// optional one only loses detail: load, and say which ones were ignored.
void GltfImporter::checkExtensions() {
  for (const std::string& ext : model_.extensionsRequired) {
    if (!kSupportedExtensions.count(ext))
      fail("extensionsRequired", "unsupported extension '" + ext +
                                     "' (the file cannot be read without it; supported: " +
                                     joined(kSupportedExtensions) + ")");
  }
  std::set<std::string> ignored;
  for (const std::string& ext : model_.extensionsUsed) {
    if (kSupportedExtensions.count(ext)) continue;
    auto partly = kPartlySupportedExtensions.find(ext);
    if (partly != kPartlySupportedExtensions.end())
      scene_.warnings.push_back("extensionsUsed: " + ext + " is read in part: " + partly->second);
    else
      ignored.insert(ext);
  }
  if (!ignored.empty())
    scene_.warnings.push_back("extensionsUsed: ignored unsupported optional extension" +
                              std::string(ignored.size() > 1 ? "s " : " ") + joined(ignored) +
                              " (the file may look different from other viewers)");
}

// --- node hierarchy -------------------------------------------------------------------------

std::vector<int> GltfImporter::rootNodes() const {
  if (!model_.scenes.empty()) {
    int s = model_.defaultScene >= 0 ? model_.defaultScene : 0;
    if (s >= static_cast<int>(model_.scenes.size()))
      fail("scene", "scene " + std::to_string(s) + " does not exist");
    return model_.scenes[s].nodes;
  }
  // No scenes: every node that is nobody's child is a root.
  std::vector<bool> isChild(model_.nodes.size(), false);
  for (const tinygltf::Node& n : model_.nodes)
    for (int c : n.children)
      if (c >= 0 && c < static_cast<int>(isChild.size())) isChild[c] = true;
  std::vector<int> roots;
  for (size_t i = 0; i < isChild.size(); ++i)
    if (!isChild[i]) roots.push_back(static_cast<int>(i));
  return roots;
}

void GltfImporter::visitNode(int index, const glm::mat4& parent, size_t depth) {
  std::string where = "nodes[" + std::to_string(index) + "]";
  if (index < 0 || index >= static_cast<int>(model_.nodes.size()))
    fail(where, "node does not exist");
  // glTF nodes form a forest, so no path can be longer than the node count.
  if (depth > model_.nodes.size()) fail(where, "node hierarchy contains a cycle");
  const tinygltf::Node& node = model_.nodes[index];
  glm::mat4 world = parent * localTransform(node);

  if (node.mesh >= 0) addMesh(node.mesh, world);
  if (node.camera >= 0) addCamera(node, world);
  addLight(node, world, where);
  for (int child : node.children) visitNode(child, world, depth + 1);
}

void GltfImporter::addCamera(const tinygltf::Node& node, const glm::mat4& world) {
  if (node.camera >= static_cast<int>(model_.cameras.size()))
    fail("cameras[" + std::to_string(node.camera) + "]", "camera does not exist");
  const tinygltf::Camera& c = model_.cameras[node.camera];
  if (c.type != "perspective") {
    scene_.warnings.push_back("skipped " + c.type + " camera " + std::to_string(node.camera));
    return;
  }
  Camera camera;
  camera.name = !c.name.empty() ? c.name : node.name;
  camera.position = transformPoint(world, glm::vec3(0.0f));
  // glTF cameras look down their local -Z with +Y up.
  camera.target = camera.position + transformDirection(world, glm::vec3(0.0f, 0.0f, -1.0f));
  camera.up = transformDirection(world, glm::vec3(0.0f, 1.0f, 0.0f));
  camera.verticalFovDegrees = glm::degrees(static_cast<float>(c.perspective.yfov));
  camera.aspectRatio = static_cast<float>(c.perspective.aspectRatio);
  camera.zNear = static_cast<float>(c.perspective.znear);
  camera.zFar = static_cast<float>(c.perspective.zfar);
  scene_.gltfCameras.push_back(camera);
}

void GltfImporter::addLight(const tinygltf::Node& node, const glm::mat4& world,
                            const std::string& where) {
  auto it = node.extensions.find("KHR_lights_punctual");
  if (it == node.extensions.end() || !it->second.IsObject()) return;
  const tinygltf::Value& index = it->second.Get("light");
  if (!index.IsNumber())
    fail(where + ".extensions.KHR_lights_punctual.light", "expected a light index");
  int l = index.GetNumberAsInt();
  if (l < 0 || l >= static_cast<int>(model_.lights.size()))
    fail(where + ".extensions.KHR_lights_punctual.light",
         "light " + std::to_string(l) + " does not exist");
  const tinygltf::Light& src = model_.lights[l];
  std::optional<LightType> type = toLightType(src.type);
  if (!type) {
    scene_.warnings.push_back("skipped light " + std::to_string(l) + " of unknown type '" +
                              src.type + "'");
    return;
  }
  PunctualLight light;
  light.name = src.name;
  light.type = *type;
  if (src.color.size() == 3) light.color = glm::vec3(glm::make_vec3(src.color.data()));
  light.intensity = static_cast<float>(src.intensity);
  light.range = static_cast<float>(src.range);
  light.innerConeAngle = static_cast<float>(src.spot.innerConeAngle);
  light.outerConeAngle = static_cast<float>(src.spot.outerConeAngle);
  // Lights shine down their node's local -Z.
  light.position = transformPoint(world, glm::vec3(0.0f));
  light.direction = transformDirection(world, glm::vec3(0.0f, 0.0f, -1.0f));
  scene_.lights.push_back(light);
}

// --- geometry -------------------------------------------------------------------------------

void GltfImporter::addMesh(int meshIndex, const glm::mat4& world) {
  if (meshIndex >= static_cast<int>(model_.meshes.size()))
    fail("meshes[" + std::to_string(meshIndex) + "]", "mesh does not exist");
  const tinygltf::Mesh& mesh = model_.meshes[meshIndex];
  for (size_t p = 0; p < mesh.primitives.size(); ++p) {
    std::string where =
        "meshes[" + std::to_string(meshIndex) + "].primitives[" + std::to_string(p) + "]";
    const tinygltf::Primitive& prim = mesh.primitives[p];
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) {
      scene_.warnings.push_back(where + ": skipped primitive of mode " + std::to_string(prim.mode) +
                                " (only TRIANGLES are loaded)");
      continue;
    }
    if (!prim.attributes.count("POSITION")) {
      scene_.warnings.push_back(where + ": skipped primitive without POSITION");
      continue;
    }
    PrimitiveData data = readPrimitive(prim, where);
    uint32_t material = materialFor(prim, where);
    appendPrimitive(data, world, material);
  }
}

uint32_t GltfImporter::materialFor(const tinygltf::Primitive& prim, const std::string& where) {
  if (prim.material >= static_cast<int>(model_.materials.size()))
    fail(where + ".material", "material " + std::to_string(prim.material) + " does not exist");
  if (prim.material >= 0) return static_cast<uint32_t>(prim.material);
  if (!defaultMaterial_) {
    defaultMaterial_ = static_cast<uint32_t>(scene_.materials.size());
    scene_.materials.push_back(defaultMaterial());
  }
  return *defaultMaterial_;
}

void GltfImporter::appendPrimitive(const PrimitiveData& d, const glm::mat4& world,
                                   uint32_t material) {
  glm::mat3 linear(world);
  glm::mat3 normalMatrix = glm::transpose(glm::inverse(linear));
  // A mirroring transform turns counter-clockwise triangles clockwise: swap two corners to
  // keep front faces (and face normals) pointing outwards. It also flips the bitangent.
  bool mirrored = glm::determinant(linear) < 0.0f;
  float bitangentSign = mirrored ? -1.0f : 1.0f;

  auto makeVertex = [&](uint32_t i) {
    Vertex v;
    v.position = transformPoint(world, d.positions[i]);
    if (!d.normals.empty()) {
      glm::vec3 n = normalMatrix * d.normals[i];
      float len = glm::length(n);
      v.normal = len > 0.0f ? n / len : glm::vec3(0.0f, 0.0f, 1.0f);
    }
    if (!d.uvs.empty()) {
      v.u = d.uvs[i].x;
      v.v = d.uvs[i].y;
    }
    if (!d.tangents.empty()) {
      glm::vec3 t = linear * glm::vec3(d.tangents[i]);
      float len = glm::length(t);
      float w = d.tangents[i].w < 0.0f ? -1.0f : 1.0f;
      if (len > 0.0f) v.tangent = glm::vec4(t / len, w * bitangentSign);
    }
    scene_.bounds.extend(v.position);
    return v;
  };

  size_t triangleCount = d.indices.size() / 3;
  if (!d.normals.empty()) {
    // Shared vertices: copy each once and reuse the index buffer.
    auto base = static_cast<uint32_t>(scene_.vertices.size());
    for (size_t i = 0; i < d.positions.size(); ++i)
      scene_.vertices.push_back(makeVertex(static_cast<uint32_t>(i)));
    for (size_t t = 0; t < triangleCount; ++t) {
      uint32_t a = d.indices[3 * t], b = d.indices[3 * t + 1], c = d.indices[3 * t + 2];
      if (mirrored) std::swap(b, c);
      scene_.indices.insert(scene_.indices.end(), {base + a, base + b, base + c});
      scene_.triangleMaterials.push_back(material);
    }
    return;
  }
  // No normals: glTF asks for flat shading, so every triangle gets its own three vertices.
  for (size_t t = 0; t < triangleCount; ++t) {
    uint32_t corner[3] = {d.indices[3 * t], d.indices[3 * t + 1], d.indices[3 * t + 2]};
    if (mirrored) std::swap(corner[1], corner[2]);
    Vertex v[3] = {makeVertex(corner[0]), makeVertex(corner[1]), makeVertex(corner[2])};
    glm::vec3 n = faceNormal(v[0].position, v[1].position, v[2].position);
    auto base = static_cast<uint32_t>(scene_.vertices.size());
    for (Vertex& vertex : v) {
      vertex.normal = n;
      scene_.vertices.push_back(vertex);
    }
    scene_.indices.insert(scene_.indices.end(), {base, base + 1, base + 2});
    scene_.triangleMaterials.push_back(material);
  }
}

}  // namespace detail

namespace {

// The JSON part of a .gltf or .glb file; empty when a .glb header is malformed (tinygltf
// then says what is wrong).
std::string gltfJson(const std::string& bytes, bool binary) {
  if (!binary) return bytes;
  auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, bytes.data() + at, sizeof v);
    return v;
  };
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) return {};
  uint32_t length = u32(12), type = u32(16);
  if (type != 0x4E4F534Au || length > bytes.size() - 20) return {};  // "JSON"
  return bytes.substr(20, length);
}

// Checks before tinygltf sees the file: its parser recurses into nested values (deep
// `extras` overflow the stack), and it stores negative indices as "absent" (-1), so a
// negative index would silently mean something else.
void precheckGltfJson(const std::string& text, const std::string& label) {
  detail::checkJsonNesting(text, label);
  Json doc = Json::parse(text, nullptr, false);
  if (!doc.is_object()) return;  // tinygltf reports syntax errors with its own wording
  auto index = [&](const Json& object, const std::string& path, const char* key) {
    auto it = object.find(key);
    if (it == object.end()) return;
    if (!it->is_number_integer() || it->get<int64_t>() < 0 ||
        it->get<int64_t>() > int64_t(INT32_MAX))
      throw Error(label + ": " + path + "." + key +
                  ": expected a non-negative integer index, got " + it->dump());
  };
  auto each = [&](const char* array, auto&& check) {
    auto it = doc.find(array);
    if (it == doc.end() || !it->is_array()) return;
    for (size_t i = 0; i < it->size(); ++i) {
      const Json& element = (*it)[i];
      if (element.is_object()) check(element, std::string(array) + "[" + std::to_string(i) + "]");
    }
  };
  index(doc, "(top level)", "scene");
  each("meshes", [&](const Json& mesh, const std::string& path) {
    auto prims = mesh.find("primitives");
    if (prims == mesh.end() || !prims->is_array()) return;
    for (size_t p = 0; p < prims->size(); ++p) {
      const Json& prim = (*prims)[p];
      if (!prim.is_object()) continue;
      std::string where = path + ".primitives[" + std::to_string(p) + "]";
      index(prim, where, "indices");
      index(prim, where, "material");
      if (auto a = prim.find("attributes"); a != prim.end() && a->is_object())
        for (const auto& [name, value] : a->items()) index(*a, where + ".attributes", name.c_str());
    }
  });
  each("nodes", [&](const Json& node, const std::string& path) {
    for (const char* key : {"mesh", "camera", "skin"}) index(node, path, key);
  });
  each("accessors", [&](const Json& acc, const std::string& path) {
    if (auto c = acc.find("count");
        c != acc.end() && c->is_number_unsigned() && c->get<uint64_t>() > kMaxAccessorCount)
      throw Error(label + ": " + path + ".count: " + c->dump() + " elements, more than the " +
                  std::to_string(kMaxAccessorCount) + " an accessor may have");
    for (const char* key : {"bufferView", "byteOffset", "count"}) index(acc, path, key);
  });
  each("bufferViews",
       [&](const Json& view, const std::string& path) { index(view, path, "buffer"); });
  each("textures", [&](const Json& texture, const std::string& path) {
    for (const char* key : {"source", "sampler"}) index(texture, path, key);
  });
}

// The file as tinygltf accepts it (see prepareForTinygltf), or nothing when it needs no change.
std::optional<std::string> preparedForTinygltf(const std::string& bytes, const std::string& json,
                                               bool binary) {
  Json doc = Json::parse(json, nullptr, false);
  if (!doc.is_object()) return std::nullopt;
  std::optional<Json> patched = detail::prepareForTinygltf(doc);
  if (!patched) return std::nullopt;
  std::string text = patched->dump();
  if (!binary) return text;
  // GLB chunks are 4-byte aligned; JSON chunks pad with spaces.
  while (text.size() % 4 != 0) text += ' ';
  uint32_t oldJsonLength;
  std::memcpy(&oldJsonLength, bytes.data() + 12, sizeof oldJsonLength);
  std::string rest = bytes.substr(20 + size_t(oldJsonLength));  // the BIN chunk, if any
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), sizeof v); };
  uint32_t total = static_cast<uint32_t>(20 + text.size() + rest.size());
  return bytes.substr(0, 8) + u32(total) + u32(static_cast<uint32_t>(text.size())) +
         u32(0x4E4F534Au) + text + rest;
}

}  // namespace

namespace detail {

Scene importGltf(const std::filesystem::path& path, const LoadOptions& options) {
  const std::string label = detail::fileLabel(path);
  if (!detail::isRegularFile(path)) throw Error(label + ": file not found");

  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".gltf" && ext != ".glb") throw Error(label + ": expected a .gltf or .glb file");

  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(label + ": cannot open file");
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const bool binary = ext == ".glb";
  const std::string json = gltfJson(bytes, binary);
  precheckGltfJson(json, label);

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keepEncodedImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  if (std::optional<std::string> patched = preparedForTinygltf(bytes, json, binary)) {
    const std::string baseDir = path.parent_path().string();
    ok = binary ? loader.LoadBinaryFromMemory(
                      &model, &err, &warn, reinterpret_cast<const unsigned char*>(patched->data()),
                      static_cast<unsigned int>(patched->size()), baseDir)
                : loader.LoadASCIIFromString(&model, &err, &warn, patched->data(),
                                             static_cast<unsigned int>(patched->size()), baseDir);
  } else {
    ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path.string())
                : loader.LoadASCIIFromFile(&model, &err, &warn, path.string());
  }
  if (!ok) {
    if (err.empty()) err = trim(warn);
    throw Error(label + ": broken glTF: " + trim(err));
  }
  detail::decodeMeshoptBufferViews(model, label);
  detail::decodeDracoPrimitives(model, label);
  Scene scene = GltfImporter(model, path, options).run();
  if (!warn.empty()) scene.warnings.push_back("tinygltf: " + trim(warn));
  return scene;
}

}  // namespace detail

Scene loadGltf(const std::filesystem::path& path, const LoadOptions& options) {
  Scene scene = detail::importGltf(path, options);
  detail::finalizeScene(scene, !scene.gltfCameras.empty());
  return scene;
}

}  // namespace guidegraph