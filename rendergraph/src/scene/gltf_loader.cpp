// glTF 2.0 import: tinygltf parses the file, this code validates it and flattens the node
// hierarchy into world-space vertex and triangle arrays.

#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <iterator>
#include <map>
#include <set>

#include "../json_text.h"
#include "gltf_compression.h"
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {
namespace {

using Json = nlohmann::json;

// Elements of an accessor without a buffer view (zeros, maybe sparse) are allocated from the
// claimed count alone, so that count is bounded; with a buffer view its bytes bound it.
constexpr size_t kMaxAccessorCount = detail::kMaxAccessorCount;

// Extensions this loader reads in full: a file may require them.
const std::set<std::string> kSupportedExtensions = {"EXT_meshopt_compression",
                                                    "KHR_draco_mesh_compression",
                                                    "KHR_lights_punctual",
                                                    "KHR_materials_emissive_strength",
                                                    "KHR_materials_pbrSpecularGlossiness",
                                                    "KHR_mesh_quantization",
                                                    "KHR_texture_transform",
                                                    // Glass (readGlass).
                                                    "KHR_materials_transmission",
                                                    "KHR_materials_ior",
                                                    "KHR_materials_volume"};

// Extensions read in part, with what is left out: a file that requires one is refused, one
// that only uses it loads with a warning saying what is ignored.
const std::map<std::string, std::string> kPartlySupportedExtensions = {
    {"KHR_materials_specular", "only specularFactor is read"}};

std::string joined(const std::set<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// glTF texture references name a texture and a TEXCOORD set; textureInfo objects of base
// colour, emissive and metallic-roughness share one type, normal textures have their own.
struct TextureInfoView {
  int index = -1;
  int texCoord = 0;
  const tinygltf::ExtensionMap* extensions = nullptr;
};

TextureInfoView textureInfoOf(const tinygltf::TextureInfo& info) {
  return {info.index, info.texCoord, &info.extensions};
}
TextureInfoView textureInfoOf(const tinygltf::NormalTextureInfo& info) {
  return {info.index, info.texCoord, &info.extensions};
}

// A textureInfo given as the raw extension JSON (KHR_materials_pbrSpecularGlossiness's
// textures reach us only as tinygltf::Value).
TextureInfoView textureInfoOf(const tinygltf::Value& info,
                              tinygltf::ExtensionMap& extensionsStorage) {
  TextureInfoView view;
  if (!info.IsObject()) return view;
  if (info.Get("index").IsInt()) view.index = info.Get("index").GetNumberAsInt();
  if (info.Get("texCoord").IsInt()) view.texCoord = info.Get("texCoord").GetNumberAsInt();
  const tinygltf::Value& extensions = info.Get("extensions");
  if (extensions.IsObject())
    for (const std::string& key : extensions.Keys()) extensionsStorage[key] = extensions.Get(key);
  view.extensions = &extensionsStorage;
  return view;
}

float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// --- KHR_materials_pbrSpecularGlossiness -> metallic-roughness ---------------------------------
// The conversion of the Khronos sample viewer and glTF-Transform: solve for the metallic value
// that reproduces the specular colour's perceived brightness over the diffuse one, then
// blend the base colour from the diffuse (dielectric) and specular (metal) interpretations.

constexpr float kDielectricSpecular = 0.04f;

float perceivedBrightness(const glm::vec3& c) {
  return std::sqrt(0.299f * c.r * c.r + 0.587f * c.g * c.g + 0.114f * c.b * c.b);
}

float solveMetallic(float diffuse, float specular, float oneMinusSpecularStrength) {
  if (specular < kDielectricSpecular) return 0.0f;
  float a = kDielectricSpecular;
  float b = diffuse * oneMinusSpecularStrength / (1.0f - kDielectricSpecular) + specular -
            2.0f * kDielectricSpecular;
  float c = kDielectricSpecular - specular;
  float discriminant = std::max(b * b - 4.0f * a * c, 0.0f);
  return std::clamp((-b + std::sqrt(discriminant)) / (2.0f * a), 0.0f, 1.0f);
}

struct MetalRough {
  glm::vec3 baseColor{1.0f};
  float metallic = 0.0f;
};

// Linear diffuse and specular colours to a linear base colour and metallic value.
MetalRough specularGlossinessToMetalRough(const glm::vec3& diffuse, const glm::vec3& specular) {
  float oneMinusSpecularStrength = 1.0f - std::max({specular.r, specular.g, specular.b});
  MetalRough out;
  out.metallic = solveMetallic(perceivedBrightness(diffuse), perceivedBrightness(specular),
                               oneMinusSpecularStrength);
  constexpr float kEpsilon = 1e-6f;
  glm::vec3 fromDiffuse = diffuse * oneMinusSpecularStrength / (1.0f - kDielectricSpecular) /
                          std::max(1.0f - out.metallic, kEpsilon);
  glm::vec3 fromSpecular =
      (specular - kDielectricSpecular * (1.0f - out.metallic)) / std::max(out.metallic, kEpsilon);
  out.baseColor = glm::clamp(glm::mix(fromDiffuse, fromSpecular, out.metallic * out.metallic),
                             glm::vec3(0.0f), glm::vec3(1.0f));
  return out;
}

// What a spec-gloss material said, kept until its textures are decoded.
struct SpecularGlossiness {
  uint32_t material = 0;
  glm::vec4 diffuseFactor{1.0f};
  glm::vec3 specularFactor{1.0f};
  float glossinessFactor = 1.0f;
  TextureRef specularGlossinessTexture;
};

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  return s;
}

bool isDataUri(const std::string& uri) {
  return uri.rfind("data:", 0) == 0;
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

WrapMode toWrapMode(int wrap) {
  switch (wrap) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return WrapMode::MirroredRepeat;
    default:
      return WrapMode::Repeat;
  }
}

Sampler toSampler(const tinygltf::Sampler& s) {
  Sampler sampler;
  sampler.wrapS = toWrapMode(s.wrapS);
  sampler.wrapT = toWrapMode(s.wrapT);
  sampler.magFilter =
      s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST ? FilterMode::Nearest : FilterMode::Linear;
  switch (s.minFilter) {
    case TINYGLTF_TEXTURE_FILTER_NEAREST:
      sampler.minFilter = FilterMode::Nearest;
      sampler.mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_LINEAR:
      sampler.mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
      sampler.minFilter = FilterMode::Nearest;
      break;
    default:
      break;  // LINEAR_MIPMAP_*, or unspecified
  }
  return sampler;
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

// Vertex data of one primitive, in the primitive's local space.
struct PrimitiveData {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   // empty: use flat face normals
  std::vector<glm::vec2> uvs;       // empty: zeros
  std::vector<glm::vec4> tangents;  // empty: none
  std::vector<uint32_t> indices;
};

class GltfImporter {
 public:
  GltfImporter(const tinygltf::Model& model, const std::filesystem::path& path,
               const LoadOptions& options)
      : model_(model), path_(path), label_(detail::fileLabel(path)), options_(options) {}

  Scene run() {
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

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(label_ + ": " + where + ": " + what);
  }

  // A required extension we cannot read would change what the file means: refuse it. An
  // optional one only loses detail: load, and say which ones were ignored.
  void checkExtensions() {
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

  std::vector<int> rootNodes() const {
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

  void visitNode(int index, const glm::mat4& parent, size_t depth = 0) {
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

  void addCamera(const tinygltf::Node& node, const glm::mat4& world) {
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

  void addLight(const tinygltf::Node& node, const glm::mat4& world, const std::string& where) {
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

  void addMesh(int meshIndex, const glm::mat4& world) {
    if (meshIndex >= static_cast<int>(model_.meshes.size()))
      fail("meshes[" + std::to_string(meshIndex) + "]", "mesh does not exist");
    const tinygltf::Mesh& mesh = model_.meshes[meshIndex];
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      std::string where =
          "meshes[" + std::to_string(meshIndex) + "].primitives[" + std::to_string(p) + "]";
      const tinygltf::Primitive& prim = mesh.primitives[p];
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) {
        scene_.warnings.push_back(where + ": skipped primitive of mode " +
                                  std::to_string(prim.mode) + " (only TRIANGLES are loaded)");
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

  PrimitiveData readPrimitive(const tinygltf::Primitive& prim, const std::string& where) const {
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
      fail(where, "triangle list has " + std::to_string(d.indices.size()) +
                      " indices, not a multiple of 3");
    for (size_t i = 0; i < d.indices.size(); ++i) {
      if (d.indices[i] >= n)
        fail("accessors[" + std::to_string(prim.indices) + "]",
             "index " + std::to_string(d.indices[i]) + " at element " + std::to_string(i) +
                 " is out of range (" + std::to_string(n) + " vertices)");
    }
    return d;
  }

  uint32_t materialFor(const tinygltf::Primitive& prim, const std::string& where) {
    if (prim.material >= static_cast<int>(model_.materials.size()))
      fail(where + ".material", "material " + std::to_string(prim.material) + " does not exist");
    if (prim.material >= 0) return static_cast<uint32_t>(prim.material);
    if (!defaultMaterial_) {
      defaultMaterial_ = static_cast<uint32_t>(scene_.materials.size());
      scene_.materials.push_back(defaultMaterial());
    }
    return *defaultMaterial_;
  }

  void appendPrimitive(const PrimitiveData& d, const glm::mat4& world, uint32_t material) {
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

  // --- accessors ------------------------------------------------------------------------------

  // Validated location of an accessor's elements inside its buffer.
  struct AccessorView {
    const unsigned char* data = nullptr;  // null: no buffer view, elements are zero
    size_t stride = 0;
    size_t count = 0;
  };

  AccessorView viewOf(int bufferViewIndex, size_t byteOffset, size_t count, size_t elementSize,
                      size_t byteStride, const std::string& where) const {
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
      fail(where, "buffer view " + std::to_string(bufferViewIndex) +
                      " runs past the end of buffer " + std::to_string(bv.buffer) + " (" +
                      std::to_string(buffer.data.size()) + " bytes loaded)");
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

  const tinygltf::Accessor& accessor(int index, const std::string& where) const {
    if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
      fail(where, "accessor " + std::to_string(index) + " does not exist");
    return model_.accessors[index];
  }

  // Reads a float-vector accessor (VEC2/3/4 of float or normalized integers), applying sparse
  // substitution, and rejects NaN / Inf so they cannot poison the BVH or the light sampler.
  template <int N>
  std::vector<glm::vec<N, float>> readVectors(int index, const std::string& what) const {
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
    AccessorView view =
        viewOf(acc.bufferView, acc.byteOffset, acc.count, elementSize, stride, where);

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
  void applySparse(const tinygltf::Accessor& acc, const std::string& where, size_t elementSize,
                   Decode&& decode, std::vector<Vec>& out) const {
    auto count = static_cast<size_t>(acc.sparse.count);
    int indexType = acc.sparse.indices.componentType;
    int indexSize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(indexType));
    if (indexSize <= 0) fail(where + " sparse.indices", "unsupported component type");
    AccessorView indices = viewOf(acc.sparse.indices.bufferView, acc.sparse.indices.byteOffset,
                                  count, indexSize, 0, where + " sparse.indices");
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

  std::vector<uint32_t> readIndices(int index, const std::string& primWhere) const {
    const tinygltf::Accessor& acc = accessor(index, primWhere + ".indices");
    std::string where = "accessors[" + std::to_string(index) + "] (" + primWhere + " indices)";
    if (acc.type != TINYGLTF_TYPE_SCALAR) fail(where, "expected SCALAR indices");
    int ct = acc.componentType;
    if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(where, "expected unsigned byte, short or int indices");
    if (acc.sparse.isSparse) fail(where, "sparse index accessors are not supported");
    auto size = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(ct)));
    size_t stride = 0;
    if (acc.bufferView >= 0 && acc.bufferView < static_cast<int>(model_.bufferViews.size()))
      stride = model_.bufferViews[acc.bufferView].byteStride;
    AccessorView view = viewOf(acc.bufferView, acc.byteOffset, acc.count, size, stride, where);
    if (!view.data) fail(where, "index accessor without buffer view");
    std::vector<uint32_t> out(acc.count);
    for (size_t i = 0; i < acc.count; ++i)
      out[i] = componentToIndex(view.data + i * view.stride, ct);
    return out;
  }

  // --- materials and textures -----------------------------------------------------------------

  TextureRef textureRef(const TextureInfoView& info, const std::string& where) {
    if (info.index < 0) return {};
    if (info.index >= static_cast<int>(model_.textures.size()))
      fail(where + ".index", "texture " + std::to_string(info.index) + " does not exist");
    TextureRef ref;
    ref.texture = info.index;
    int texCoord = info.texCoord;
    if (info.extensions) {
      auto it = info.extensions->find("KHR_texture_transform");
      if (it != info.extensions->end())
        ref.transform =
            textureTransform(it->second, where + ".extensions.KHR_texture_transform", texCoord);
    }
    if (texCoord != 0) {
      // Only TEXCOORD_0 reaches the vertex array; the reference is kept for completeness.
      scene_.warnings.push_back(where + ": uses TEXCOORD_" + std::to_string(texCoord) +
                                ", only TEXCOORD_0 is loaded");
    }
    ref.texCoord = static_cast<uint32_t>(std::max(texCoord, 0));
    return ref;
  }

  // Reads KHR_texture_transform; its texCoord, when given, overrides the textureInfo's.
  TextureTransform textureTransform(const tinygltf::Value& ext, const std::string& where,
                                    int& texCoord) const {
    if (!ext.IsObject()) fail(where, "expected an object");
    auto number = [&](const tinygltf::Value& v, const std::string& field) {
      double d = v.GetNumberAsDouble();
      if (!v.IsNumber() || !std::isfinite(d) || std::abs(d) > 3.4e38)
        fail(where + "." + field, "expected a finite number");
      return static_cast<float>(d);
    };
    auto vec2 = [&](const char* field, glm::vec2 fallback) {
      if (!ext.Has(field)) return fallback;
      const tinygltf::Value& v = ext.Get(field);
      if (!v.IsArray() || v.ArrayLen() != 2) fail(where + "." + field, "expected 2 numbers");
      return glm::vec2(number(v.Get(0), std::string(field) + "[0]"),
                       number(v.Get(1), std::string(field) + "[1]"));
    };
    TextureTransform t;
    t.offset = vec2("offset", glm::vec2(0.0f));
    t.scale = vec2("scale", glm::vec2(1.0f));
    if (ext.Has("rotation")) t.rotation = number(ext.Get("rotation"), "rotation");
    if (ext.Has("texCoord")) {
      const tinygltf::Value& v = ext.Get("texCoord");
      if (!v.IsInt() || v.GetNumberAsInt() < 0)
        fail(where + ".texCoord", "expected a non-negative integer");
      texCoord = v.GetNumberAsInt();
    }
    return t;
  }

  // --- glass: KHR_materials_transmission, KHR_materials_ior, KHR_materials_volume ------------

  // An optional number field of a material extension, which must lie in [lo, hi]; `expected`
  // says so in words for the error.
  std::optional<float> extensionNumber(const tinygltf::Value& ext, const std::string& key,
                                       const std::string& where, double lo, double hi,
                                       const std::string& expected) const {
    if (!ext.Has(key)) return std::nullopt;
    const tinygltf::Value& v = ext.Get(key);
    double x = v.IsNumber() ? v.GetNumberAsDouble() : std::nan("");
    if (!v.IsNumber() || !std::isfinite(x) || x < lo || x > hi)
      fail(where + "." + key, "expected " + expected + ", got " + jsonOf(v));
    return static_cast<float>(x);
  }

  static std::string jsonOf(const tinygltf::Value& v) {
    if (v.IsNumber()) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", v.GetNumberAsDouble());
      return text;
    }
    if (v.IsString()) return "\"" + v.Get<std::string>() + "\"";
    if (v.IsArray()) return "an array";
    if (v.IsObject()) return "an object";
    if (v.IsBool()) return v.Get<bool>() ? "true" : "false";
    return "null";
  }

  const tinygltf::Value* materialExtension(const tinygltf::Material& src, const std::string& name,
                                           const std::string& where) const {
    auto it = src.extensions.find(name);
    if (it == src.extensions.end()) return nullptr;
    if (!it->second.IsObject()) fail(where + ".extensions." + name, "expected an object");
    return &it->second;
  }

  void readGlass(const tinygltf::Material& src, const std::string& where, Material& m) {
    const double inf = std::numeric_limits<double>::infinity();
    if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_transmission", where)) {
      std::string at = where + ".extensions.KHR_materials_transmission";
      if (auto f = extensionNumber(*ext, "transmissionFactor", at, 0.0, 1.0, "a number in [0, 1]"))
        m.transmissionFactor = *f;
      if (ext->Has("transmissionTexture")) {
        const tinygltf::Value& t = ext->Get("transmissionTexture");
        std::string tat = at + ".transmissionTexture";
        if (!t.IsObject() || !t.Get("index").IsInt())
          fail(tat, "expected a textureInfo object with an integer index");
        tinygltf::ExtensionMap extensions;
        m.transmissionTexture = textureRef(textureInfoOf(t, extensions), tat);
      }
    }
    if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_ior", where)) {
      std::string at = where + ".extensions.KHR_materials_ior";
      if (auto ior = extensionNumber(*ext, "ior", at, 0.0, inf, "0 or a number >= 1")) {
        if (*ior != 0.0f && *ior < 1.0f)
          fail(at + ".ior", "expected 0 or a number >= 1, got " + jsonOf(ext->Get("ior")));
        m.ior = *ior;
      }
    }
    if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_volume", where)) {
      std::string at = where + ".extensions.KHR_materials_volume";
      if (auto t = extensionNumber(*ext, "thicknessFactor", at, 0.0, inf, "a number >= 0"))
        m.thicknessFactor = *t;
      if (auto d = extensionNumber(*ext, "attenuationDistance", at, 0.0, inf, "a number > 0")) {
        if (!(*d > 0.0f)) fail(at + ".attenuationDistance", "expected a number > 0, got 0");
        m.attenuationDistance = *d;
      }
      if (ext->Has("attenuationColor")) {
        const tinygltf::Value& c = ext->Get("attenuationColor");
        bool ok = c.IsArray() && c.ArrayLen() == 3;
        for (size_t i = 0; ok && i < 3; ++i) {
          double x = c.Get(int(i)).IsNumber() ? c.Get(int(i)).GetNumberAsDouble() : -1.0;
          ok = x >= 0.0 && x <= 1.0;
          if (ok) m.attenuationColor[int(i)] = static_cast<float>(x);
        }
        if (!ok) fail(at + ".attenuationColor", "expected 3 numbers in [0, 1]");
      }
    }
  }

  Material convertMaterial(const tinygltf::Material& src, int index) {
    std::string where = "materials[" + std::to_string(index) + "]";
    const tinygltf::PbrMetallicRoughness& pbr = src.pbrMetallicRoughness;
    Material m;
    m.name = src.name;
    if (pbr.baseColorFactor.size() == 4)
      m.baseColorFactor = glm::vec4(glm::make_vec4(pbr.baseColorFactor.data()));
    m.metallicFactor = static_cast<float>(pbr.metallicFactor);
    m.roughnessFactor = static_cast<float>(pbr.roughnessFactor);
    if (src.emissiveFactor.size() == 3)
      m.emissiveFactor = glm::vec3(glm::make_vec3(src.emissiveFactor.data()));
    auto strength = src.extensions.find("KHR_materials_emissive_strength");
    if (strength != src.extensions.end() && strength->second.IsObject()) {
      const tinygltf::Value& s = strength->second.Get("emissiveStrength");
      if (s.IsNumber()) m.emissiveStrength = static_cast<float>(s.GetNumberAsDouble());
    }
    auto specular = src.extensions.find("KHR_materials_specular");
    if (specular != src.extensions.end() && specular->second.IsObject()) {
      const tinygltf::Value& f = specular->second.Get("specularFactor");
      if (f.IsNumber()) m.specularFactor = static_cast<float>(f.GetNumberAsDouble());
    }
    readGlass(src, where, m);
    if (src.alphaMode == "MASK")
      m.alphaMode = AlphaMode::Mask;
    else if (src.alphaMode == "BLEND")
      m.alphaMode = AlphaMode::Blend;
    m.alphaCutoff = static_cast<float>(src.alphaCutoff);
    m.doubleSided = src.doubleSided;
    m.normalScale = static_cast<float>(src.normalTexture.scale);
    m.baseColorTexture = textureRef(textureInfoOf(pbr.baseColorTexture),
                                    where + ".pbrMetallicRoughness.baseColorTexture");
    m.metallicRoughnessTexture =
        textureRef(textureInfoOf(pbr.metallicRoughnessTexture),
                   where + ".pbrMetallicRoughness.metallicRoughnessTexture");
    m.normalTexture = textureRef(textureInfoOf(src.normalTexture), where + ".normalTexture");
    m.emissiveTexture = textureRef(textureInfoOf(src.emissiveTexture), where + ".emissiveTexture");
    auto specGloss = src.extensions.find("KHR_materials_pbrSpecularGlossiness");
    if (specGloss != src.extensions.end())
      readSpecularGlossiness(specGloss->second, index,
                             where + ".extensions.KHR_materials_pbrSpecularGlossiness", m);
    return m;
  }

  // The spec-gloss parameters replace pbrMetallicRoughness (the extension's own rule); the
  // colours are converted once the textures are decoded (convertSpecularGlossiness).
  void readSpecularGlossiness(const tinygltf::Value& ext, int index, const std::string& where,
                              Material& m) {
    if (!ext.IsObject()) fail(where, "expected an object");
    // `count` numbers in [0, 1]: an array, or a plain number when count is 1.
    auto numbers = [&](const char* field, int count, float* out) {
      if (!ext.Has(field)) return;
      const tinygltf::Value& v = ext.Get(field);
      auto unit = [&](const tinygltf::Value& n, const std::string& at) {
        double d = n.GetNumberAsDouble();
        if (!n.IsNumber() || !(d >= 0.0 && d <= 1.0)) fail(at, "expected a number in [0, 1]");
        return static_cast<float>(d);
      };
      if (count == 1) {
        out[0] = unit(v, where + "." + field);
        return;
      }
      if (!v.IsArray() || static_cast<int>(v.ArrayLen()) != count)
        fail(where + "." + field, "expected " + std::to_string(count) + " numbers");
      for (int i = 0; i < count; ++i)
        out[i] = unit(v.Get(i), where + "." + field + "[" + std::to_string(i) + "]");
    };
    SpecularGlossiness sg;
    sg.material = static_cast<uint32_t>(index);
    numbers("diffuseFactor", 4, &sg.diffuseFactor.x);
    numbers("specularFactor", 3, &sg.specularFactor.x);
    numbers("glossinessFactor", 1, &sg.glossinessFactor);
    tinygltf::ExtensionMap diffuseExtensions, specularExtensions;
    m.baseColorTexture = textureRef(textureInfoOf(ext.Get("diffuseTexture"), diffuseExtensions),
                                    where + ".diffuseTexture");
    sg.specularGlossinessTexture =
        textureRef(textureInfoOf(ext.Get("specularGlossinessTexture"), specularExtensions),
                   where + ".specularGlossinessTexture");
    m.metallicRoughnessTexture = {};
    specularGlossiness_.push_back(sg);
  }

  // Mean linear colour of a decoded texture (sRGB-decoded where `srgb`), or `fallback` when
  // it has no texels (textures not loaded).
  glm::vec4 meanColor(const TextureRef& ref, bool srgb, glm::vec4 fallback) const {
    if (!ref.valid()) return fallback;
    const SceneTexture& t = scene_.textures[size_t(ref.texture)];
    size_t pixels = size_t(t.width) * t.height;
    if (pixels == 0 || t.rgba8.size() < pixels * 4) return fallback;
    glm::dvec4 sum(0.0);
    for (size_t i = 0; i < pixels; ++i) {
      for (int c = 0; c < 4; ++c) {
        float v = t.rgba8[4 * i + size_t(c)] / 255.0f;
        sum[c] += (srgb && c < 3) ? srgbToLinear(v) : v;
      }
    }
    return glm::vec4(sum / double(pixels));
  }

  // Converts one spec-gloss material. Exact for factors; with textures, see docs/scenes.md:
  // the diffuse texture is kept as the base colour texture, scaled so its mean becomes the
  // converted base colour, and a specular-glossiness texture becomes a new metallic-roughness
  // texture whose metallic values are solved per texel against the mean diffuse colour.
  void convertSpecularGlossiness(const SpecularGlossiness& sg) {
    Material& m = scene_.materials[sg.material];
    glm::vec4 diffuseMean = sg.diffuseFactor * meanColor(m.baseColorTexture, true, glm::vec4(1.0f));
    glm::vec4 specGlossMean = meanColor(sg.specularGlossinessTexture, true, glm::vec4(1.0f));
    glm::vec3 specularMean = sg.specularFactor * glm::vec3(specGlossMean);
    MetalRough converted = specularGlossinessToMetalRough(glm::vec3(diffuseMean), specularMean);

    glm::vec3 baseColor = converted.baseColor;
    if (m.baseColorTexture.valid()) {
      // The texture multiplies the factor: choose the factor that maps the texture's mean to
      // the converted colour.
      glm::vec3 textureMean =
          glm::vec3(diffuseMean) / glm::max(glm::vec3(sg.diffuseFactor), glm::vec3(1e-6f));
      baseColor = glm::clamp(converted.baseColor / glm::max(textureMean, glm::vec3(1e-6f)),
                             glm::vec3(0.0f), glm::vec3(1.0f));
    }
    m.baseColorFactor = glm::vec4(baseColor, sg.diffuseFactor.a);
    m.metallicFactor = converted.metallic;
    m.roughnessFactor = 1.0f - sg.glossinessFactor * specGlossMean.a;
    if (!sg.specularGlossinessTexture.valid()) return;

    const SceneTexture& source = scene_.textures[size_t(sg.specularGlossinessTexture.texture)];
    SceneTexture metalRough;
    metalRough.name = source.name + " (metallic-roughness from specular-glossiness)";
    metalRough.width = source.width;
    metalRough.height = source.height;
    metalRough.sampler = source.sampler;
    size_t pixels = size_t(source.width) * source.height;
    if (source.rgba8.size() >= pixels * 4) {
      metalRough.rgba8.resize(pixels * 4);
      for (size_t i = 0; i < pixels; ++i) {
        const uint8_t* texel = &source.rgba8[4 * i];
        glm::vec3 specular = sg.specularFactor * glm::vec3(srgbToLinear(texel[0] / 255.0f),
                                                           srgbToLinear(texel[1] / 255.0f),
                                                           srgbToLinear(texel[2] / 255.0f));
        float glossiness = sg.glossinessFactor * texel[3] / 255.0f;
        MetalRough local = specularGlossinessToMetalRough(glm::vec3(diffuseMean), specular);
        uint8_t* out = &metalRough.rgba8[4 * i];
        out[0] = 255;  // occlusion: none
        out[1] = static_cast<uint8_t>(std::lround((1.0f - glossiness) * 255.0f));
        out[2] = static_cast<uint8_t>(std::lround(local.metallic * 255.0f));
        out[3] = 255;
      }
    }
    m.metallicFactor = 1.0f;
    m.roughnessFactor = 1.0f;
    m.metallicRoughnessTexture = sg.specularGlossinessTexture;
    m.metallicRoughnessTexture.texture = static_cast<int32_t>(scene_.textures.size());
    scene_.textures.push_back(std::move(metalRough));
  }

  // glTF stores base colour and emissive textures sRGB-encoded, everything else linear.
  std::vector<bool> srgbTextures() const {
    std::vector<bool> srgb(model_.textures.size(), false);
    for (const Material& m : scene_.materials) {
      if (m.baseColorTexture.valid()) srgb[m.baseColorTexture.texture] = true;
      if (m.emissiveTexture.valid()) srgb[m.emissiveTexture.texture] = true;
    }
    return srgb;
  }

  void loadTextures() {
    std::vector<bool> srgb = srgbTextures();
    std::map<int, detail::DecodedImage> decoded;  // images may be shared by several textures
    for (size_t i = 0; i < model_.textures.size(); ++i) {
      const tinygltf::Texture& src = model_.textures[i];
      std::string where = "textures[" + std::to_string(i) + "]";
      SceneTexture texture;
      texture.name = src.name;
      texture.srgb = srgb[i];
      if (src.sampler >= static_cast<int>(model_.samplers.size()))
        fail(where + ".sampler", "sampler " + std::to_string(src.sampler) + " does not exist");
      if (src.sampler >= 0) texture.sampler = toSampler(model_.samplers[src.sampler]);
      if (src.source < 0) {
        // e.g. only a KHR_texture_basisu / EXT_texture_webp source: stay white.
        scene_.warnings.push_back(where + ": no PNG/JPEG source, left blank");
      } else if (src.source >= static_cast<int>(model_.images.size())) {
        fail(where + ".source", "image " + std::to_string(src.source) + " does not exist");
      } else if (options_.loadTextures) {
        auto it = decoded.find(src.source);
        if (it == decoded.end()) it = decoded.emplace(src.source, decodeImage(src.source)).first;
        texture.width = it->second.width;
        texture.height = it->second.height;
        texture.rgba8 = it->second.rgba8;
      }
      if (texture.name.empty()) texture.name = model_.images[std::max(src.source, 0)].name;
      scene_.textures.push_back(std::move(texture));
    }
  }

  detail::DecodedImage decodeImage(int index) const {
    const tinygltf::Image& image = model_.images[index];
    std::string where = label_ + ": images[" + std::to_string(index) + "]";
    bool external = !image.uri.empty() && !isDataUri(image.uri);
    if (image.image.empty() && external) {
      // tinygltf only warns about missing external images; for us a missing texture is fatal.
      std::filesystem::path file = path_.parent_path() / image.uri;
      std::error_code ec;
      if (!std::filesystem::exists(file, ec))
        throw Error(where + ".uri: texture file not found: " + file.string());
      if (std::filesystem::is_regular_file(file, ec) && std::filesystem::file_size(file, ec) == 0)
        throw Error(where + ".uri: texture file is empty (0 bytes): " + file.string());
      throw Error(where + ".uri: cannot read texture file: " + file.string());
    }
    std::string hint = external ? image.uri : image.mimeType;
    return detail::decodeImageRgba8(image.image, hint, where);
  }

  const tinygltf::Model& model_;
  std::filesystem::path path_;
  std::string label_;
  LoadOptions options_;
  Scene scene_;
  std::optional<uint32_t> defaultMaterial_;
  std::vector<SpecularGlossiness> specularGlossiness_;
};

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
