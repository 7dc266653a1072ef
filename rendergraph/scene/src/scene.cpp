// Scene-level helpers: cameras, emitters, feature detection and the loader entry point.

#include "guidegraph/scene.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "internal.h"

namespace guidegraph {
namespace {

constexpr float kPi = 3.14159265358979323846f;

std::string lowercase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A camera that looks at the whole scene from +Z, for files that bring no camera.
Camera framingCamera(const Bounds3& bounds) {
  Camera camera;
  camera.name = "framing";
  if (bounds.empty()) return camera;
  float radius = std::max(0.5f * glm::length(bounds.diagonal()), 1e-3f);
  float halfFov = glm::radians(camera.verticalFovDegrees) * 0.5f;
  float distance = radius / std::sin(halfFov);
  camera.target = bounds.center();
  camera.position = camera.target + glm::vec3(0.0f, 0.0f, distance);
  camera.zNear = std::max(1e-4f, distance - radius) * 0.01f;
  return camera;
}

bool hasAnyLight(const Scene& scene) {
  bool sunShines = scene.sun && std::max({scene.sun->radiance.r, scene.sun->radiance.g,
                                          scene.sun->radiance.b}) > 0.0f;
  // An environment counts even at intensity 0: somebody chose it.
  return !scene.emissiveTriangles.empty() || !scene.lights.empty() || sunShines ||
         scene.environment.has_value();
}

// Uniform radiance 1 from every direction: what glTF viewers light an unlit file with. It
// has no file (`path` stays empty).
EnvironmentMap neutralEnvironment() {
  EnvironmentMap env;
  env.width = 8;
  env.height = 4;
  env.rgb.assign(size_t(env.width) * env.height * 3, 1.0f);
  return env;
}

// Which materials at least one triangle uses.
std::vector<bool> usedMaterials(const Scene& scene) {
  std::vector<bool> used(scene.materials.size(), false);
  for (uint32_t m : scene.triangleMaterials)
    if (m < used.size()) used[m] = true;
  return used;
}

}  // namespace

glm::vec2 TextureTransform::apply(glm::vec2 uv) const {
  glm::vec4 m = linearPart();
  return offset + glm::vec2(m.x * uv.x + m.y * uv.y, m.z * uv.x + m.w * uv.y);
}

glm::vec4 TextureTransform::linearPart() const {
  // Rotation times scale, the order KHR_texture_transform prescribes (T * R * S).
  float c = std::cos(rotation), s = std::sin(rotation);
  return {c * scale.x, s * scale.y, -s * scale.x, c * scale.y};
}

bool Material::isEmissive() const {
  glm::vec3 e = emission();
  return std::max({e.r, e.g, e.b}) > 0.0f;
}

glm::vec3 Material::absorption() const {
  if (!std::isfinite(attenuationDistance) || !(attenuationDistance > 0.0f)) return glm::vec3(0.0f);
  // An attenuation colour of 0 would absorb infinitely; 1e-4 is dark enough after one distance.
  glm::vec3 color = glm::clamp(attenuationColor, glm::vec3(1e-4f), glm::vec3(1.0f));
  return -glm::log(color) / attenuationDistance;
}

Camera CameraPath::evaluate(float t, const Camera& base) const {
  Camera camera = base;
  if (keyframes.empty()) return camera;
  auto at = [&](const CameraKeyframe& k) {
    camera.position = k.position;
    camera.target = k.target;
    return camera;
  };
  if (!(t > keyframes.front().time)) return at(keyframes.front());  // also catches NaN
  if (t >= keyframes.back().time) return at(keyframes.back());
  // First keyframe strictly after t; its predecessor is at or before t.
  auto next = std::upper_bound(keyframes.begin(), keyframes.end(), t,
                               [](float time, const CameraKeyframe& k) { return time < k.time; });
  const CameraKeyframe& a = *(next - 1);
  const CameraKeyframe& b = *next;
  float span = b.time - a.time;
  float s = span > 0.0f ? (t - a.time) / span : 1.0f;
  camera.position = glm::mix(a.position, b.position, s);
  camera.target = glm::mix(a.target, b.target, s);
  return camera;
}

std::vector<EmissiveTriangle> findEmissiveTriangles(const Scene& scene) {
  std::vector<EmissiveTriangle> emitters;
  for (uint32_t t = 0; t < scene.triangleCount(); ++t) {
    uint32_t m = scene.triangleMaterials[t];
    if (m >= scene.materials.size() || !scene.materials[m].isEmissive()) continue;
    glm::uvec3 tri = scene.triangle(t);
    const glm::vec3& p0 = scene.vertices[tri.x].position;
    const glm::vec3& p1 = scene.vertices[tri.y].position;
    const glm::vec3& p2 = scene.vertices[tri.z].position;
    float area = 0.5f * glm::length(glm::cross(p1 - p0, p2 - p0));
    // Zero-area triangles cannot be sampled: leave them out of the light distribution.
    if (!(area > 0.0f)) continue;
    glm::vec3 radiance = scene.materials[m].emission();
    emitters.push_back({t, radiance, area, kPi * area * luminance(radiance)});
  }
  return emitters;
}

SceneFeatures SceneFeatures::forceAll() {
  SceneFeatures f;
  f.emissiveTriangles = f.analyticLights = f.sun = f.envMap = true;
  f.textures = f.normalMaps = f.alphaMask = f.glossy = true;
  return f;
}

std::vector<std::pair<std::string, std::string>> SceneFeatures::defines() const {
  const std::pair<bool, const char*> table[] = {
      {emissiveTriangles, "HAS_EMISSIVE_TRIANGLES"},
      {analyticLights, "HAS_ANALYTIC_LIGHTS"},
      {sun, "HAS_SUN"},
      {envMap, "HAS_ENV_MAP"},
      {textures, "HAS_TEXTURES"},
      {normalMaps, "HAS_NORMAL_MAPS"},
      {alphaMask, "HAS_ALPHA_MASK"},
      {glossy, "HAS_GLOSSY"},
  };
  std::vector<std::pair<std::string, std::string>> result;
  for (const auto& [enabled, name] : table)
    if (enabled) result.emplace_back(name, "1");
  return result;
}

SceneFeatures detectFeatures(const Scene& scene) {
  SceneFeatures f;
  f.emissiveTriangles = !scene.emissiveTriangles.empty();
  f.analyticLights = !scene.lights.empty();
  f.sun = scene.sun.has_value() &&
          std::max({scene.sun->radiance.r, scene.sun->radiance.g, scene.sun->radiance.b}) > 0.0f;
  f.envMap = scene.environment.has_value() && scene.environment->intensity > 0.0f;
  std::vector<bool> used = usedMaterials(scene);
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    if (!used[i]) continue;
    const Material& m = scene.materials[i];
    f.textures |= m.baseColorTexture.valid() || m.metallicRoughnessTexture.valid() ||
                  m.normalTexture.valid() || m.emissiveTexture.valid() ||
                  (m.isTransmissive() && m.transmissionTexture.valid());
    f.normalMaps |= m.normalTexture.valid();
    f.alphaMask |= m.alphaMode == AlphaMode::Mask;
    f.glossy |= m.isGlossy();
  }
  return f;
}

Scene loadScene(const std::filesystem::path& path, const LoadOptions& options) {
  std::string name = lowercase(path.filename().string());
  if (endsWith(name, ".gltf") || endsWith(name, ".glb")) return loadGltf(path, options);
  if (endsWith(name, ".json")) return loadSceneDescription(path, options);
  throw Error(detail::fileLabel(path) +
              ": unknown scene file type (expected .gltf, .glb or .scene.json)");
}

namespace detail {

void finalizeScene(Scene& scene, bool haveCamera) {
  scene.emissiveTriangles = findEmissiveTriangles(scene);
  if (!haveCamera) {
    scene.camera = framingCamera(scene.bounds);
    scene.warnings.push_back(
        "no usable camera (the glTF file has no perspective camera and no scene description "
        "sets one): the default camera frames the bounding box from outside, from +Z");
  }
  if (!hasAnyLight(scene)) {
    scene.environment = neutralEnvironment();
    scene.warnings.push_back(
        "no light (no emissive material, punctual light, sun or environment): the scene is lit "
        "by a neutral white environment of radiance 1, as glTF viewers do");
  }
}

}  // namespace detail
}  // namespace guidegraph
