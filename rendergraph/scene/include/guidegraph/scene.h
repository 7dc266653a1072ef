// guidegraph scene: CPU-side scene representation and loaders.
//
// A Scene is everything the renderer needs, flattened into world space and laid out so that the
// big arrays can be uploaded to GPU storage buffers as they are (std430-compatible structs):
//
//   - glTF 2.0 (.gltf / .glb) geometry, metallic-roughness materials, textures,
//     KHR_lights_punctual lights and perspective cameras, with the extensions exporters use:
//     EXT_meshopt_compression and KHR_draco_mesh_compression (decoded on load),
//     KHR_mesh_quantization, KHR_texture_transform (applied in the shaders' uv lookup),
//     KHR_materials_pbrSpecularGlossiness (converted to metallic-roughness), and
//     KHR_materials_emissive_strength, and glass from KHR_materials_transmission,
//     KHR_materials_ior and KHR_materials_volume (see Material). A required extension outside this
//     list is an error; an optional one is a warning (docs/scenes.md lists what is approximated);
//   - a scene description (*.scene.json) that wraps a glTF file and adds material overrides,
//     a sun, an environment map, a camera and a camera path.
//
// Scene description format (all fields except "gltf" optional; paths relative to the JSON file):
//
//   {
//     "gltf": "../sponza/sponza.glb",
//     "materialOverrides": [            // applied in order; "name" may be "*" (all materials)
//       { "name": "default", "baseColor": [0.8, 0.8, 0.8], "metallic": 0.0, "roughness": 0.3,
//         "emissive": [0, 0, 0], "emissiveStrength": 1.0, "doubleSided": true,
//         "alphaMode": "MASK", "alphaCutoff": 0.5 },
//       { "index": 2, "roughness": 0.1, "specular": 1.0 },
//       { "name": "window", "roughness": 0.0, "transmission": 1.0, "ior": 1.5,
//         "attenuationColor": [0.9, 1.0, 0.9], "attenuationDistance": 0.5 }
//     ],
//     "sun": { "direction": [0.3, 1.0, 0.2], "radiance": [20, 19, 17],
//              "angularDiameterDegrees": 0.53 },
//     "environment": { "path": "../hdri/kloppenheim_05_1k.hdr", "intensity": 1.0,
//                      "rotationDegrees": 90 },
//     "camera": { "position": [0, 1, 5], "target": [0, 1, 0], "up": [0, 1, 0],
//                 "verticalFovDegrees": 45 },
//     "cameraPath": [ { "time": 0, "position": [..], "target": [..] }, ... ]
//   }
//
// Unknown fields are errors, so that a typo does not silently change a benchmark.
//
// Defaults, each announced in Scene::warnings: a scene with no emitter, punctual light, sun or
// environment is lit by a neutral white environment (radiance 1); without a camera from the
// glTF file or the description, the camera frames the bounding box from outside (from +Z).
//
// Units follow glTF: metres, radians inside the glTF file, degrees in the scene description,
// point/spot intensity in candela, directional intensity in lux, emission as linear radiance.

#pragma once

#include <cstdint>
#include <filesystem>
#include <glm/glm.hpp>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "guidegraph/bounds.h"
#include "guidegraph/camera.h"
#include "guidegraph/error.h"

namespace guidegraph {

// ---------------------------------------------------------------------------------------------
// Geometry (Bounds3 is a core type: guidegraph/bounds.h)

// One world-space vertex. 48 bytes, vec4-aligned: usable as a std430 struct
//   struct Vertex { vec3 position; float u; vec3 normal; float v; vec4 tangent; };
struct Vertex {
  glm::vec3 position{0.0f};
  float u = 0.0f;
  glm::vec3 normal{0.0f, 0.0f, 1.0f};  // unit length; flat face normal if glTF had none
  float v = 0.0f;
  // xyz: unit tangent, w: bitangent sign (+1/-1), as in glTF. All zero when the primitive has
  // no TANGENT attribute (shaders then derive a frame from the normal or from uv derivatives).
  glm::vec4 tangent{0.0f};

  glm::vec2 uv() const { return {u, v}; }
  bool hasTangent() const { return tangent.w != 0.0f; }
};
static_assert(sizeof(Vertex) == 48, "Vertex must match its std430 layout");

// ---------------------------------------------------------------------------------------------
// Materials and textures

enum class AlphaMode : uint32_t { Opaque = 0, Mask = 1, Blend = 2 };
enum class WrapMode : uint32_t { Repeat = 0, ClampToEdge = 1, MirroredRepeat = 2 };
enum class FilterMode : uint32_t { Nearest = 0, Linear = 1 };

// How a texture is sampled (glTF sampler). glTF's default is repeat + implementation-chosen
// filtering; we choose linear.
struct Sampler {
  WrapMode wrapS = WrapMode::Repeat;
  WrapMode wrapT = WrapMode::Repeat;
  FilterMode magFilter = FilterMode::Linear;
  FilterMode minFilter = FilterMode::Linear;
  bool mipmaps = true;  // false only when the glTF minFilter was plain NEAREST or LINEAR
};

// A decoded texture (one per glTF texture, i.e. image + sampler), always RGBA8.
struct SceneTexture {
  std::string name;
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> rgba8;  // width * height * 4 bytes, rows top to bottom
  // True for textures used as base colour or emissive colour: the bytes are sRGB-encoded and
  // kept raw, so the shader (or an *_SRGB image view) must decode them.
  bool srgb = false;
  Sampler sampler;
};

// KHR_texture_transform of one texture reference: the uv a texture is sampled at is
// offset + rotate(rotation) * (scale * uv), with the extension's rotation convention
// (u' = cos r * u + sin r * v, v' = -sin r * u + cos r * v).
struct TextureTransform {
  glm::vec2 offset{0.0f};
  float rotation = 0.0f;  // radians
  glm::vec2 scale{1.0f};

  glm::vec2 apply(glm::vec2 uv) const;
  // Row-major 2x2 linear part (x, y: the row giving u'; z, w: the row giving v').
  glm::vec4 linearPart() const;
  bool isIdentity() const {
    return offset == glm::vec2(0.0f) && rotation == 0.0f && scale == glm::vec2(1.0f);
  }
};

// Reference from a material to Scene::textures.
struct TextureRef {
  int32_t texture = -1;   // index into Scene::textures, -1 when absent
  uint32_t texCoord = 0;  // glTF TEXCOORD set; only set 0 is loaded into Vertex::u/v
  TextureTransform transform;

  bool valid() const { return texture >= 0; }
};

// glTF metallic-roughness material. Factors multiply the corresponding textures.
struct Material {
  std::string name;
  glm::vec4 baseColorFactor{1.0f};  // linear RGBA
  float metallicFactor = 1.0f;
  float roughnessFactor = 1.0f;
  glm::vec3 emissiveFactor{0.0f};  // linear RGB
  float emissiveStrength = 1.0f;   // KHR_materials_emissive_strength
  // KHR_materials_specular specularFactor: scales the dielectric specular layer; 0 gives a
  // pure Lambertian surface (white-furnace and closed-form tests rely on it).
  float specularFactor = 1.0f;
  AlphaMode alphaMode = AlphaMode::Opaque;
  float alphaCutoff = 0.5f;  // used only with AlphaMode::Mask
  bool doubleSided = false;
  float normalScale = 1.0f;
  TextureRef baseColorTexture;
  TextureRef metallicRoughnessTexture;  // G: roughness, B: metallic
  TextureRef normalTexture;
  TextureRef emissiveTexture;

  // --- Glass: KHR_materials_transmission, KHR_materials_ior, KHR_materials_volume ----------
  // The path tracer blends the metal-rough BRDF with a rough dielectric BSDF (GGX microfacet
  // reflection and refraction, Walter et al. 2007; a delta interface below roughness ~0.03) by
  // transmission x (1 - metallic). The dielectric's transmission is tinted by the base colour.
  // Surfaces refract at their real geometry: a ray entering the winding's front side goes
  // from air into `ior`, one leaving through a back face goes back out, double-sided or not.
  // thicknessFactor is kept but not used (it approximates geometry a path tracer traces), and
  // a transmissive material without KHR_materials_volume refracts like one with it (it is not
  // treated as thin-walled). Inside, light is absorbed as exp(-absorption() distance) on every
  // segment that ends at one of the material's back faces.
  float transmissionFactor = 0.0f;  // [0, 1]
  TextureRef transmissionTexture;   // R: multiplies transmissionFactor
  // >= 1; 0 is glTF's "Fresnel is 1 everywhere" (no light is transmitted). It also sets F0 of
  // the transmissive lobe only: the opaque BRDF keeps F0 = 0.04.
  float ior = 1.5f;
  float thicknessFactor = 0.0f;
  glm::vec3 attenuationColor{1.0f};  // [0, 1], the colour white light turns after one distance
  float attenuationDistance = std::numeric_limits<float>::infinity();  // > 0; inf: clear

  // Beer-Lambert coefficients -ln(attenuationColor) / attenuationDistance per metre (0: clear);
  // a colour channel of 0 absorbs as a channel of 1e-4 would, so the result stays finite.
  glm::vec3 absorption() const;
  bool isTransmissive() const { return transmissionFactor > 0.0f && metallicFactor < 1.0f; }
  // -------------------------------------------------------------------------------------------

  // Emitted radiance before the emissive texture is applied.
  glm::vec3 emission() const { return emissiveFactor * emissiveStrength; }
  bool isEmissive() const;
  // "Glossy" means a path guider must handle a non-diffuse lobe.
  bool isGlossy() const { return roughnessFactor < 0.5f || metallicFactor > 0.0f; }
};

// ---------------------------------------------------------------------------------------------
// Lights and cameras (Camera is a core type: guidegraph/camera.h)

enum class LightType : uint32_t { Point = 0, Spot = 1, Directional = 2 };

// KHR_lights_punctual light, placed by its node.
struct PunctualLight {
  std::string name;
  LightType type = LightType::Point;
  glm::vec3 color{1.0f};                        // linear RGB
  float intensity = 1.0f;                       // candela (point, spot) or lux (directional)
  float range = 0.0f;                           // 0 = infinite
  float innerConeAngle = 0.0f;                  // radians, spot only
  float outerConeAngle = 0.78539816339744831f;  // radians, spot only
  glm::vec3 position{0.0f};                     // world space (unused for directional)
  glm::vec3 direction{0.0f, 0.0f, -1.0f};       // world space, direction the light shines in
};

// The sun: a distant disc light.
struct Sun {
  glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit vector from the scene towards the sun
  glm::vec3 radiance{0.0f};               // linear RGB radiance of the disc
  float angularDiameterDegrees = 0.53f;
};

// Equirectangular environment map, linear float RGB.
struct EnvironmentMap {
  std::filesystem::path path;  // empty for the default white environment (no file)
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<float> rgb;  // width * height * 3 floats, rows top (+Y) to bottom
  float intensity = 1.0f;
  float rotationDegrees = 0.0f;  // rotation about +Y
};

struct CameraKeyframe {
  float time = 0.0f;  // seconds
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f, 0.0f, -1.0f};
};

// Keyframes sorted by non-decreasing time.
struct CameraPath {
  std::vector<CameraKeyframe> keyframes;

  bool empty() const { return keyframes.empty(); }
  float duration() const { return empty() ? 0.0f : keyframes.back().time - keyframes.front().time; }
  // Linear interpolation of position and target at time t, clamped to the path's time range;
  // all other camera parameters come from `base`. Returns `base` for an empty path.
  Camera evaluate(float t, const Camera& base) const;
};

// ---------------------------------------------------------------------------------------------
// Emitters

// A triangle whose material emits light; the basis of a light distribution sampled by power.
struct EmissiveTriangle {
  uint32_t triangle = 0;     // index into Scene::triangleMaterials (and indices / 3)
  glm::vec3 radiance{0.0f};  // Material::emission(); the emissive texture may only scale it down
  float area = 0.0f;         // world-space area
  // Emitted power of a one-sided Lambertian emitter, pi * area * luminance(radiance);
  // double-sided materials emit twice this.
  float power = 0.0f;
};

// ---------------------------------------------------------------------------------------------
// Scene

struct Scene {
  std::filesystem::path sourcePath;  // the file passed to loadScene()
  std::filesystem::path gltfPath;    // the glTF file the geometry came from

  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;            // 3 per triangle, into vertices
  std::vector<uint32_t> triangleMaterials;  // 1 per triangle, into materials
  // The glTF materials in file order, then (only if some primitive has none) one named
  // "default": grey diffuse, deliberately not glTF's metallic default, so geometry-only files
  // such as Sponza render as diffuse until a scene description overrides it.
  std::vector<Material> materials;
  std::vector<SceneTexture> textures;

  std::vector<PunctualLight> lights;
  std::optional<Sun> sun;
  // The scene description's, or a neutral white one (empty path) when nothing emits light.
  std::optional<EnvironmentMap> environment;
  std::vector<EmissiveTriangle> emissiveTriangles;  // triangles with emission > 0 and area > 0

  std::vector<Camera> gltfCameras;  // perspective cameras found on glTF nodes
  // The active camera: the scene description's, else the first glTF camera, else one that
  // frames the scene bounds from outside (with a warning).
  Camera camera;
  CameraPath cameraPath;

  Bounds3 bounds;  // of all vertices
  // Things skipped while loading (e.g. line primitives, unsupported optional extensions) and
  // defaults chosen (camera, white environment); the command-line tools print them.
  std::vector<std::string> warnings;

  size_t triangleCount() const { return triangleMaterials.size(); }
  glm::uvec3 triangle(size_t i) const {
    return {indices[3 * i], indices[3 * i + 1], indices[3 * i + 2]};
  }
  // The camera at time t: interpolated along cameraPath, or `camera` when there is no path.
  Camera cameraAt(float t) const { return cameraPath.evaluate(t, camera); }
};

struct LoadOptions {
  bool loadTextures = true;        // false: Scene::textures keep metadata but no texels
  bool loadEnvironmentMap = true;  // false: EnvironmentMap keeps metadata but no texels
};

// Loads a *.json scene description or a bare .gltf / .glb file (chosen by extension).
Scene loadScene(const std::filesystem::path& path, const LoadOptions& options = {});
// Loads a glTF 2.0 file (.gltf or .glb) on its own.
Scene loadGltf(const std::filesystem::path& path, const LoadOptions& options = {});
// Loads a scene description (see the top of this file).
Scene loadSceneDescription(const std::filesystem::path& path, const LoadOptions& options = {});

// The scene description format as a JSON Schema (draft 2020-12; docs/schema/scene.schema.json,
// printed by `guidegraph passes --json-schema scene`). loadSceneDescription takes its field
// names from it.
const nlohmann::ordered_json& sceneDescriptionJsonSchema();

// Loads an equirectangular .hdr / .exr file as linear float RGB (intensity 1, no rotation).
EnvironmentMap loadEnvironmentMap(const std::filesystem::path& path);

// Recomputes Scene::emissiveTriangles (call after editing materials or geometry).
std::vector<EmissiveTriangle> findEmissiveTriangles(const Scene& scene);

// Rec. 709 luminance of linear RGB.
inline float luminance(const glm::vec3& rgb) {
  return 0.2126f * rgb.r + 0.7152f * rgb.g + 0.0722f * rgb.b;
}

// ---------------------------------------------------------------------------------------------
// Features: which shader code paths a scene needs.

struct SceneFeatures {
  bool emissiveTriangles = false;  // at least one triangle with emission
  bool analyticLights = false;     // KHR_lights_punctual lights
  bool sun = false;                // a sun with non-zero radiance
  bool envMap = false;             // an environment map
  bool textures = false;           // a used material samples a texture
  bool normalMaps = false;         // a used material has a normal texture
  bool alphaMask = false;          // a used material has alphaMode MASK
  bool glossy = false;             // a used material has roughness < 0.5 or metallic > 0

  // Every feature on: one shader variant that handles any scene.
  static SceneFeatures forceAll();
  // {"HAS_EMISSIVE_TRIANGLES", "1"}, ... for the enabled features only, so shaders may test
  // them with either #ifdef or #if. Names: HAS_EMISSIVE_TRIANGLES, HAS_ANALYTIC_LIGHTS,
  // HAS_SUN, HAS_ENV_MAP, HAS_TEXTURES, HAS_NORMAL_MAPS, HAS_ALPHA_MASK, HAS_GLOSSY.
  std::vector<std::pair<std::string, std::string>> defines() const;

  bool operator==(const SceneFeatures&) const = default;
};

// Derives features from what the scene really contains; materials no triangle uses are ignored.
SceneFeatures detectFeatures(const Scene& scene);

// ---------------------------------------------------------------------------------------------
// Texture atlas: all textures resized into the layers of one 2D array image, so shaders can
// sample any texture without descriptor indexing.

struct TextureAtlas {
  uint32_t layerSize = 0;   // width == height, a power of two
  uint32_t layerCount = 0;  // == number of textures (at least 1: a white layer if none)
  // layerCount * layerSize * layerSize * 4 bytes, layer-major, raw bytes (sRGB layers stay
  // sRGB-encoded; see srgbLayers).
  std::vector<uint8_t> texels;
  std::vector<uint32_t> layerOfTexture;  // Scene::textures index -> layer
  std::vector<uint8_t> srgbLayers;       // 1 where the layer holds sRGB-encoded colour
};

// Resizes each texture to a common square power-of-two layer size (the next power of two of
// the largest texture dimension, at most maxLayerSize) with a box filter when shrinking and a
// bilinear filter when enlarging; sRGB textures are filtered in linear space.
TextureAtlas packTextureAtlas(std::span<const SceneTexture> textures, uint32_t maxLayerSize = 1024);

// Resamples one RGBA8 image (exposed for tests and tools).
std::vector<uint8_t> resizeRgba8(std::span<const uint8_t> rgba8, uint32_t width, uint32_t height,
                                 uint32_t newWidth, uint32_t newHeight, bool srgb);

}  // namespace guidegraph
