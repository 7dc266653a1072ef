// Scene description (*.scene.json) loading: a glTF file plus overrides and extra lights.
// The format is documented at the top of guidegraph/scene.h.

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../../src/json_text.h"  // the core's strict JSON reading
#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph {
namespace {

using Json = nlohmann::json;

using SchemaJson = nlohmann::ordered_json;

// The scene description's JSON Schema (draft 2020-12). The reader below takes its field names
// from here; ranges are repeated there as checks with messages.
SchemaJson vec3Schema(const char* description) {
  return {{"type", "array"},
          {"items", {{"type", "number"}}},
          {"minItems", 3},
          {"maxItems", 3},
          {"description", description}};
}

SchemaJson numberSchema(double minimum, double maximum, const char* description) {
  return {
      {"type", "number"}, {"minimum", minimum}, {"maximum", maximum}, {"description", description}};
}

SchemaJson objectSchema(SchemaJson properties, std::vector<std::string> required = {}) {
  SchemaJson s = {
      {"type", "object"}, {"properties", std::move(properties)}, {"additionalProperties", false}};
  if (!required.empty()) s["required"] = SchemaJson(required);
  return s;
}

SchemaJson materialOverrideSchema() {
  SchemaJson s = objectSchema({
      {"name", {{"type", "string"}, {"description", "material name, or \"*\" for all"}}},
      {"index", {{"type", "integer"}, {"minimum", 0}, {"description", "material index"}}},
      {"baseColor",
       {{"type", "array"},
        {"items", {{"type", "number"}}},
        {"minItems", 3},
        {"maxItems", 4},
        {"description", "linear RGB or RGBA"}}},
      {"metallic", numberSchema(0, 1, "metallic factor")},
      {"roughness", numberSchema(0, 1, "perceptual roughness")},
      {"specular", numberSchema(0, 1, "KHR_materials_specular factor; 0: Lambertian")},
      {"emissive", vec3Schema("emissive factor, linear RGB, non-negative")},
      {"emissiveStrength", numberSchema(0, 1e30, "KHR_materials_emissive_strength")},
      {"doubleSided", {{"type", "boolean"}}},
      {"alphaMode", {{"enum", {"OPAQUE", "MASK", "BLEND"}}}},
      {"alphaCutoff", numberSchema(0, 1, "used with alphaMode MASK")},
      {"transmission", numberSchema(0, 1, "KHR_materials_transmission: the glass share")},
      {"ior",
       {{"type", "number"},
        {"minimum", 0},
        {"maximum", 1e4},
        {"not", {{"exclusiveMinimum", 0}, {"exclusiveMaximum", 1}}},
        {"description", "KHR_materials_ior: 0 (Fresnel 1) or at least 1"}}},
      {"attenuationColor",
       {{"type", "array"},
        {"items", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
        {"minItems", 3},
        {"maxItems", 3},
        {"description", "KHR_materials_volume: linear RGB left after attenuationDistance"}}},
      {"attenuationDistance",
       {{"type", "number"},
        {"exclusiveMinimum", 0},
        {"maximum", 1e30},
        {"description", "KHR_materials_volume: metres"}}},
  });
  SchemaJson byName = {{"required", SchemaJson::array({"name"})}};
  SchemaJson byIndex = {{"required", SchemaJson::array({"index"})}};
  s["oneOf"] = SchemaJson::array({byName, byIndex});
  return s;
}

SchemaJson cameraKeyframeSchema() {
  return objectSchema({{"time", {{"type", "number"}, {"description", "seconds, non-decreasing"}}},
                       {"position", vec3Schema("camera position")},
                       {"target", vec3Schema("point looked at")}},
                      {"time", "position", "target"});
}

const SchemaJson& sceneSchema() {
  static const SchemaJson schema = [] {
    SchemaJson s = objectSchema(
        {{"$schema", {{"type", "string"}}},
         {"description", {{"type", "string"}}},
         {"gltf",
          {{"type", "string"}, {"description", ".gltf or .glb file, relative to this file"}}},
         {"materialOverrides",
          {{"type", "array"},
           {"items", materialOverrideSchema()},
           {"description", "applied in order"}}},
         {"sun", objectSchema({{"direction", vec3Schema("towards the sun, non-zero")},
                               {"radiance", vec3Schema("linear RGB radiance of the disc")},
                               {"angularDiameterDegrees", numberSchema(1e-4, 90, "disc size")}},
                              {"direction", "radiance"})},
         {"environment",
          objectSchema(
              {{"path", {{"type", "string"}, {"description", "equirectangular .hdr/.exr"}}},
               {"intensity", numberSchema(0, 1e30, "radiance scale")},
               {"rotationDegrees", {{"type", "number"}, {"description", "about +Y"}}}},
              {"path"})},
         {"camera",
          objectSchema({{"position", vec3Schema("camera position")},
                        {"target", vec3Schema("point looked at")},
                        {"up", vec3Schema("up vector, non-zero")},
                        {"verticalFovDegrees", numberSchema(1e-3, 179, "vertical field of view")}},
                       {"position", "target"})},
         {"cameraPath", {{"type", "array"}, {"items", cameraKeyframeSchema()}}}},
        {"gltf"});
    s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
    s["$id"] = "https://guidegraph.dev/schema/scene.schema.json";
    s["title"] = "guidegraph scene description";
    s["description"] =
        "Generated by `guidegraph passes --json-schema scene` (format: guidegraph/scene.h, "
        "docs/scenes.md).";
    return s;
  }();
  return schema;
}

const SchemaJson& fieldSchema(const char* field) {
  return sceneSchema().at("properties").at(field);
}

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

  // Typos must not silently drop a setting, so unknown fields are errors. The known fields are
  // the properties of the object's JSON Schema, so the schema and the reader cannot drift.
  void expectOnlyFields(const Json& j, const std::string& path,
                        const nlohmann::ordered_json& objectSchema) const {
    const nlohmann::ordered_json& known = objectSchema.at("properties");
    for (const auto& item : j.items()) {
      if (known.contains(item.key())) continue;
      std::string list;
      for (const auto& k : known.items())
        if (k.key() != "$schema") list += std::string(list.empty() ? "" : ", ") + k.key();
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

// The glass fields, as KHR_materials_transmission, _ior and _volume name and bound them.
void applyGlassOverride(const JsonReader& r, const Json& o, const std::string& path, Material& m) {
  auto field = [&](const char* key) { return r.join(path, key); };
  if (o.contains("transmission"))
    m.transmissionFactor = r.numberInRange(o["transmission"], field("transmission"), 0, 1);
  if (o.contains("ior")) {
    float ior = r.numberInRange(o["ior"], field("ior"), 0, 1e4f);
    if (ior != 0.0f && ior < 1.0f) r.fail(field("ior"), "expected 0 or a number in [1, 10000]");
    m.ior = ior;
  }
  if (o.contains("attenuationColor")) {
    std::vector<float> c = r.numbers(o["attenuationColor"], field("attenuationColor"), 3, 3);
    for (float x : c) {
      if (!(x >= 0.0f && x <= 1.0f))
        r.fail(field("attenuationColor"), "expected 3 numbers in [0, 1]");
    }
    m.attenuationColor = glm::vec3(c[0], c[1], c[2]);
  }
  if (o.contains("attenuationDistance"))
    m.attenuationDistance =
        r.numberInRange(o["attenuationDistance"], field("attenuationDistance"), 1e-30f, 1e30f);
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
  applyGlassOverride(r, o, path, m);
}

void applyMaterialOverrides(const JsonReader& r, const Json& list, Scene& scene) {
  const std::string path = "materialOverrides";
  if (!list.is_array()) r.fail(path, "expected an array of objects");
  for (size_t i = 0; i < list.size(); ++i) {
    std::string p = r.index(path, i);
    const Json& o = list[i];
    r.expectObject(o, p);
    r.expectOnlyFields(o, p, fieldSchema("materialOverrides").at("items"));
    for (size_t m : overrideTargets(r, o, p, scene.materials))
      applyMaterialOverride(r, o, p, scene.materials[m]);
  }
}

Sun readSun(const JsonReader& r, const Json& j) {
  const std::string path = "sun";
  r.expectObject(j, path);
  r.expectOnlyFields(j, path, fieldSchema("sun"));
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
  r.expectOnlyFields(j, path, fieldSchema("environment"));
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
  r.expectOnlyFields(j, path, fieldSchema("camera"));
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
    r.expectOnlyFields(k, p, fieldSchema("cameraPath").at("items"));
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

const nlohmann::ordered_json& sceneDescriptionJsonSchema() {
  return sceneSchema();
}

Scene loadSceneDescription(const std::filesystem::path& path, const LoadOptions& options) {
  const std::string label = detail::fileLabel(path);
  Json doc = parseJsonFile(path);
  JsonReader r(label);
  if (!doc.is_object()) throw Error(label + ": expected a JSON object at the top level");
  r.expectOnlyFields(doc, "", sceneSchema());
  if (doc.contains("$schema")) r.string(doc["$schema"], "$schema");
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
