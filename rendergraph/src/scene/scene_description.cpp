// Scene description (*.scene.json) loading: a glTF file plus overrides and extra lights.
// The format is documented at the top of guidegraph/scene.h.

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../json_text.h"
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {
namespace {

using Json = nlohmann::json;

// Reads typed values out of the JSON document; every failure names the file and JSON path.
class JsonReader {
 public:
  explicit JsonReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(file_ + ": " + path + ": " + what);
  }

  void expectObject(const Json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, "expected an object");
  }

  // Typos must not silently drop a setting, so unknown fields are errors.
  void expectOnlyFields(const Json& j, const std::string& path,
                        std::initializer_list<const char*> known) const {
    for (const auto& item : j.items()) {
      bool found = false;
      for (const char* k : known) found |= item.key() == k;
      if (found) continue;
      std::string list;
      for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
      fail(join(path, item.key()), "unknown field (expected one of: " + list + ")");
    }
  }

  float number(const Json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected a number");
    // Checked as the float it is stored in: 1e39 would become infinity.
    if (!detail::isFloatValue(j))
      fail(path,
           "expected a number within float range (magnitude at most 3.4e38), got " + j.dump());
    return j.get<float>();
  }

  float numberInRange(const Json& j, const std::string& path, float lo, float hi) const {
    float v = number(j, path);
    if (v < lo || v > hi) fail(path, "expected a number in [" + fmt(lo) + ", " + fmt(hi) + "]");
    return v;
  }

  bool boolean(const Json& j, const std::string& path) const {
    if (!j.is_boolean()) fail(path, "expected true or false");
    return j.get<bool>();
  }

  std::string string(const Json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string");
    return j.get<std::string>();
  }

  // An array of `count` numbers; `count2` allows a second accepted length (e.g. RGB or RGBA).
  std::vector<float> numbers(const Json& j, const std::string& path, size_t count,
                             size_t count2 = 0) const {
    bool lengthOk = j.is_array() && (j.size() == count || (count2 && j.size() == count2));
    bool allNumbers = lengthOk;
    if (lengthOk)
      for (const Json& e : j) allNumbers &= e.is_number();
    if (!allNumbers) {
      std::string n = std::to_string(count) + (count2 ? " or " + std::to_string(count2) : "");
      fail(path, "expected an array of " + n + " numbers");
    }
    // Checked as the floats they are stored in: 1e39 would become infinity.
    for (size_t i = 0; i < j.size(); ++i)
      if (!detail::isFloatValue(j[i]))
        fail(index(path, i),
             "expected a number within float range (magnitude at most 3.4e38), "
             "got " +
                 j[i].dump());
    std::vector<float> v;
    for (const Json& e : j) v.push_back(e.get<float>());
    return v;
  }

  glm::vec3 vec3(const Json& j, const std::string& path) const {
    std::vector<float> v = numbers(j, path, 3);
    return {v[0], v[1], v[2]};
  }

  glm::vec3 nonNegativeVec3(const Json& j, const std::string& path) const {
    glm::vec3 v = vec3(j, path);
    if (v.x < 0.0f || v.y < 0.0f || v.z < 0.0f) fail(path, "expected non-negative values");
    return v;
  }

  glm::vec3 unitVec3(const Json& j, const std::string& path) const {
    glm::vec3 v = vec3(j, path);
    float len = glm::length(v);
    if (!(len > 0.0f)) fail(path, "expected a non-zero vector");
    if (!std::isfinite(len)) fail(path, "expected a vector whose length fits a float");
    return v / len;
  }

  // A camera or camera-path key: the view direction must exist and be finite, the same rule
  // for both.
  void checkView(const glm::vec3& position, const glm::vec3& target, const std::string& targetPath,
                 const std::string& positionPath) const {
    float distance = glm::length(target - position);
    if (!(distance > 0.0f)) fail(targetPath, "expected a point different from " + positionPath);
    if (!std::isfinite(distance))
      fail(targetPath, "expected a point whose distance to " + positionPath + " fits a float");
  }

  const Json& required(const Json& object, const std::string& path, const char* key) const {
    auto it = object.find(key);
    if (it == object.end()) fail(join(path, key), "missing required field");
    return *it;
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  static std::string index(const std::string& path, size_t i) {
    return path + "[" + std::to_string(i) + "]";
  }

 private:
  static std::string fmt(float v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

  std::string file_;
};

Json parseJsonFile(const std::filesystem::path& path) {
  const std::string label = detail::fileLabel(path);
  if (!detail::isRegularFile(path)) throw Error(label + ": file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(label + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  // Nesting limit, duplicate keys, syntax and number range: errors name the file and where.
  return detail::parseStrictJson<Json>(text.str(), label);
}

// Materials an override applies to: by "index", by "name", or all with name "*".
std::vector<size_t> overrideTargets(const JsonReader& r, const Json& o, const std::string& path,
                                    const std::vector<Material>& materials) {
  bool hasName = o.contains("name"), hasIndex = o.contains("index");
  if (hasName == hasIndex) r.fail(path, "expected exactly one of \"name\" or \"index\"");
  if (hasIndex) {
    const Json& j = o["index"];
    if (!j.is_number_integer() || j.get<int64_t>() < 0)
      r.fail(r.join(path, "index"), "expected a non-negative integer");
    auto i = j.get<uint64_t>();
    if (i >= materials.size())
      r.fail(r.join(path, "index"), "material " + std::to_string(i) + " does not exist (" +
                                        std::to_string(materials.size()) + " materials)");
    return {static_cast<size_t>(i)};
  }
  std::string name = r.string(o["name"], r.join(path, "name"));
  std::vector<size_t> targets;
  for (size_t i = 0; i < materials.size(); ++i)
    if (name == "*" || materials[i].name == name) targets.push_back(i);
  if (targets.empty()) {
    std::string names;
    for (const Material& m : materials) names += (names.empty() ? "'" : ", '") + m.name + "'";
    r.fail(r.join(path, "name"), "no material named '" + name + "' (materials: " + names + ")");
  }
  return targets;
}

void applyMaterialOverride(const JsonReader& r, const Json& o, const std::string& path,
                           Material& m) {
  auto field = [&](const char* key) { return r.join(path, key); };
  if (o.contains("baseColor")) {
    std::vector<float> c = r.numbers(o["baseColor"], field("baseColor"), 3, 4);
    m.baseColorFactor = glm::vec4(c[0], c[1], c[2], c.size() == 4 ? c[3] : m.baseColorFactor.a);
  }
  if (o.contains("metallic"))
    m.metallicFactor = r.numberInRange(o["metallic"], field("metallic"), 0, 1);
  if (o.contains("roughness"))
    m.roughnessFactor = r.numberInRange(o["roughness"], field("roughness"), 0, 1);
  if (o.contains("specular"))
    m.specularFactor = r.numberInRange(o["specular"], field("specular"), 0, 1);
  if (o.contains("emissive"))
    m.emissiveFactor = r.nonNegativeVec3(o["emissive"], field("emissive"));
  if (o.contains("emissiveStrength"))
    m.emissiveStrength =
        r.numberInRange(o["emissiveStrength"], field("emissiveStrength"), 0, 1e30f);
  if (o.contains("doubleSided")) m.doubleSided = r.boolean(o["doubleSided"], field("doubleSided"));
  if (o.contains("alphaMode")) {
    std::string mode = r.string(o["alphaMode"], field("alphaMode"));
    if (mode == "OPAQUE")
      m.alphaMode = AlphaMode::Opaque;
    else if (mode == "MASK")
      m.alphaMode = AlphaMode::Mask;
    else if (mode == "BLEND")
      m.alphaMode = AlphaMode::Blend;
    else
      r.fail(field("alphaMode"), "expected \"OPAQUE\", \"MASK\" or \"BLEND\"");
  }
  if (o.contains("alphaCutoff"))
    m.alphaCutoff = r.numberInRange(o["alphaCutoff"], field("alphaCutoff"), 0, 1);
}

void applyMaterialOverrides(const JsonReader& r, const Json& list, Scene& scene) {
  const std::string path = "materialOverrides";
  if (!list.is_array()) r.fail(path, "expected an array of objects");
  for (size_t i = 0; i < list.size(); ++i) {
    std::string p = r.index(path, i);
    const Json& o = list[i];
    r.expectObject(o, p);
    r.expectOnlyFields(o, p,
                       {"name", "index", "baseColor", "metallic", "roughness", "specular",
                        "emissive", "emissiveStrength", "doubleSided", "alphaMode", "alphaCutoff"});
    for (size_t m : overrideTargets(r, o, p, scene.materials))
      applyMaterialOverride(r, o, p, scene.materials[m]);
  }
}

Sun readSun(const JsonReader& r, const Json& j) {
  const std::string path = "sun";
  r.expectObject(j, path);
  r.expectOnlyFields(j, path, {"direction", "radiance", "angularDiameterDegrees"});
  Sun sun;
  sun.direction = r.unitVec3(r.required(j, path, "direction"), "sun.direction");
  sun.radiance = r.nonNegativeVec3(r.required(j, path, "radiance"), "sun.radiance");
  if (j.contains("angularDiameterDegrees"))
    sun.angularDiameterDegrees =
        r.numberInRange(j["angularDiameterDegrees"], "sun.angularDiameterDegrees", 1e-4f, 90.0f);
  return sun;
}

EnvironmentMap readEnvironment(const JsonReader& r, const Json& j, const std::filesystem::path& dir,
                               const LoadOptions& options) {
  const std::string path = "environment";
  r.expectObject(j, path);
  r.expectOnlyFields(j, path, {"path", "intensity", "rotationDegrees"});
  std::filesystem::path file = dir / r.string(r.required(j, path, "path"), "environment.path");
  if (!detail::isRegularFile(file)) r.fail("environment.path", "file not found: " + file.string());
  EnvironmentMap env;
  if (options.loadEnvironmentMap) env = loadEnvironmentMap(file);
  env.path = file;
  if (j.contains("intensity"))
    env.intensity = r.numberInRange(j["intensity"], "environment.intensity", 0.0f, 1e30f);
  if (j.contains("rotationDegrees"))
    env.rotationDegrees = r.number(j["rotationDegrees"], "environment.rotationDegrees");
  return env;
}

Camera readCamera(const JsonReader& r, const Json& j, Camera camera) {
  const std::string path = "camera";
  r.expectObject(j, path);
  r.expectOnlyFields(j, path, {"position", "target", "up", "verticalFovDegrees"});
  camera.name = "scene description";
  camera.position = r.vec3(r.required(j, path, "position"), "camera.position");
  camera.target = r.vec3(r.required(j, path, "target"), "camera.target");
  r.checkView(camera.position, camera.target, "camera.target", "camera.position");
  camera.up = j.contains("up") ? r.unitVec3(j["up"], "camera.up") : glm::vec3(0.0f, 1.0f, 0.0f);
  if (j.contains("verticalFovDegrees"))
    camera.verticalFovDegrees =
        r.numberInRange(j["verticalFovDegrees"], "camera.verticalFovDegrees", 1e-3f, 179.0f);
  return camera;
}

CameraPath readCameraPath(const JsonReader& r, const Json& j) {
  const std::string path = "cameraPath";
  if (!j.is_array()) r.fail(path, "expected an array of keyframe objects");
  CameraPath cameraPath;
  for (size_t i = 0; i < j.size(); ++i) {
    std::string p = r.index(path, i);
    const Json& k = j[i];
    r.expectObject(k, p);
    r.expectOnlyFields(k, p, {"time", "position", "target"});
    CameraKeyframe key;
    key.time = r.number(r.required(k, p, "time"), r.join(p, "time"));
    key.position = r.vec3(r.required(k, p, "position"), r.join(p, "position"));
    key.target = r.vec3(r.required(k, p, "target"), r.join(p, "target"));
    r.checkView(key.position, key.target, r.join(p, "target"), r.join(p, "position"));
    if (!cameraPath.keyframes.empty() && key.time < cameraPath.keyframes.back().time)
      r.fail(r.join(p, "time"), "expected keyframe times in non-decreasing order");
    cameraPath.keyframes.push_back(key);
  }
  return cameraPath;
}

}  // namespace

Scene loadSceneDescription(const std::filesystem::path& path, const LoadOptions& options) {
  const std::string label = detail::fileLabel(path);
  Json doc = parseJsonFile(path);
  JsonReader r(label);
  if (!doc.is_object()) throw Error(label + ": expected a JSON object at the top level");
  r.expectOnlyFields(
      doc, "",
      {"description", "gltf", "materialOverrides", "sun", "environment", "camera", "cameraPath"});
  if (doc.contains("description")) r.string(doc["description"], "description");

  const std::filesystem::path dir = path.parent_path();
  auto gltfIt = doc.find("gltf");
  if (gltfIt == doc.end() || !gltfIt->is_string())
    r.fail("gltf", "expected a string (path of a .gltf or .glb file, relative to this file)");
  std::filesystem::path gltfPath = dir / gltfIt->get<std::string>();
  if (!detail::isRegularFile(gltfPath)) r.fail("gltf", "file not found: " + gltfPath.string());

  Scene scene = detail::importGltf(gltfPath, options);
  scene.sourcePath = path;
  scene.gltfPath = gltfPath;
  bool haveCamera = !scene.gltfCameras.empty();

  if (doc.contains("materialOverrides")) applyMaterialOverrides(r, doc["materialOverrides"], scene);
  if (doc.contains("sun")) scene.sun = readSun(r, doc["sun"]);
  if (doc.contains("environment"))
    scene.environment = readEnvironment(r, doc["environment"], dir, options);
  if (doc.contains("camera")) {
    scene.camera = readCamera(r, doc["camera"], scene.camera);
    haveCamera = true;
  }
  if (doc.contains("cameraPath")) scene.cameraPath = readCameraPath(r, doc["cameraPath"]);

  // Overrides may have changed which triangles emit.
  detail::finalizeScene(scene, haveCamera);
  return scene;
}

}  // namespace guidegraph
