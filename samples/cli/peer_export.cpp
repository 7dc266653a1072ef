#include "peer_export.h"

#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "guidegraph/error.h"
#include "guidegraph/image_io.h"
#include "guidegraph/scene.h"

namespace guidegraph::cli {
namespace {

using OJson = nlohmann::ordered_json;

static_assert(std::endian::native == std::endian::little,
              "the PLY files are written as binary_little_endian straight from memory");

// Every number the manifest carries must be finite: Mitsuba would turn a NaN factor into a
// black (or NaN) image that still times, which is worse than refusing.
OJson vec3(const glm::vec3& v, const std::string& file, const std::string& field) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(v[i])) throw Error(file + ": " + field + ": not a finite number");
  }
  return OJson::array({v.x, v.y, v.z});
}

float finite(float v, const std::string& file, const std::string& field) {
  if (!std::isfinite(v)) throw Error(file + ": " + field + ": not a finite number");
  return v;
}

// One binary PLY of the triangles of one material, vertices renumbered densely so each file
// holds only what its faces use. Positions and shading normals only: textures are not exported.
size_t writePly(const Scene& scene, const std::vector<uint32_t>& triangles,
                const std::filesystem::path& file) {
  std::vector<int32_t> local(scene.vertices.size(), -1);
  std::vector<uint32_t> order;
  std::vector<int32_t> faces;
  faces.reserve(triangles.size() * 3);
  for (uint32_t t : triangles) {
    glm::uvec3 tri = scene.triangle(t);
    for (int k = 0; k < 3; ++k) {
      uint32_t v = tri[k];
      if (local[v] < 0) {
        local[v] = int32_t(order.size());
        order.push_back(v);
      }
      faces.push_back(local[v]);
    }
  }
  std::ostringstream out;
  out << "ply\nformat binary_little_endian 1.0\ncomment guidegraph export-scene\n"
      << "element vertex " << order.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\n"
      << "element face " << triangles.size() << "\nproperty list uchar int vertex_indices\n"
      << "end_header\n";
  std::string bytes = out.str();
  bytes.reserve(bytes.size() + order.size() * 24 + triangles.size() * 13);
  for (uint32_t v : order) {
    const Vertex& vertex = scene.vertices[v];
    float data[6] = {vertex.position.x, vertex.position.y, vertex.position.z,
                     vertex.normal.x,   vertex.normal.y,   vertex.normal.z};
    bytes.append(reinterpret_cast<const char*>(data), sizeof data);
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    bytes.push_back(char(3));
    bytes.append(reinterpret_cast<const char*>(&faces[3 * t]), 3 * sizeof(int32_t));
  }
  std::ofstream stream(file, std::ios::binary);
  stream.write(bytes.data(), std::streamsize(bytes.size()));
  if (!stream.good()) throw Error(file.string() + ": cannot write the PLY file");
  return order.size();
}

// True when every texel has the same colour: a constant emitter is then exact and cheaper.
bool isUniform(const EnvironmentMap& env, glm::vec3& colour) {
  if (env.rgb.size() < 3) return false;
  colour = {env.rgb[0], env.rgb[1], env.rgb[2]};
  for (size_t i = 3; i + 2 < env.rgb.size(); i += 3) {
    if (env.rgb[i] != colour.r || env.rgb[i + 1] != colour.g || env.rgb[i + 2] != colour.b)
      return false;
  }
  return true;
}

}  // namespace

namespace {

glm::vec3 meanEmissiveTexture(const Scene& scene, const Material& m);

PeerExport writeExport(const Scene& scene, const std::filesystem::path& staging) {
  const std::string source = scene.sourcePath.string();

  PeerExport result;
  OJson manifest;
  manifest["format"] = "guidegraph-peer-scene";
  manifest["version"] = 1;
  manifest["source"] = std::filesystem::absolute(scene.sourcePath).lexically_normal().string();

  const Camera& c = scene.camera;
  float fov = finite(c.verticalFovDegrees, source, "camera.verticalFovDegrees");
  if (!(fov > 0.0f && fov < 180.0f))
    throw Error(source + ": camera.verticalFovDegrees: " + std::to_string(fov) +
                " is outside (0, 180), which a perspective sensor cannot take");
  manifest["camera"] = {{"position", vec3(c.position, source, "camera.position")},
                        {"target", vec3(c.target, source, "camera.target")},
                        {"up", vec3(c.up, source, "camera.up")},
                        {"verticalFovDegrees", fov}};

  OJson materials = OJson::array();
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Material& m = scene.materials[i];
    std::string at = "materials[" + std::to_string(i) + "] (" + m.name + ")";
    materials.push_back({
        {"name", m.name},
        {"baseColor", vec3(glm::vec3(m.baseColorFactor), source, at + ".baseColor")},
        {"metallic", finite(m.metallicFactor, source, at + ".metallic")},
        {"roughness", finite(m.roughnessFactor, source, at + ".roughness")},
        {"specular", finite(m.specularFactor, source, at + ".specular")},
        {"transmission",
         finite(m.isTransmissive() ? m.transmissionFactor : 0.0f, source, at + ".transmission")},
        {"ior", finite(m.ior, source, at + ".ior")},
        {"emission", vec3(m.emission() * meanEmissiveTexture(scene, m), source, at + ".emission")},
        {"doubleSided", m.doubleSided},
        {"textured", m.baseColorTexture.valid() || m.metallicRoughnessTexture.valid() ||
                         m.normalTexture.valid() || m.emissiveTexture.valid() ||
                         m.transmissionTexture.valid()},
    });
  }
  manifest["materials"] = materials;

  std::map<uint32_t, std::vector<uint32_t>> byMaterial;
  for (uint32_t t = 0; t < scene.triangleCount(); ++t)
    byMaterial[scene.triangleMaterials[t]].push_back(t);
  OJson meshes = OJson::array(), emitters = OJson::array();
  for (auto& [material, triangles] : byMaterial) {
    if (material >= scene.materials.size())
      throw Error(source + ": triangleMaterials: material " + std::to_string(material) +
                  " does not exist (" + std::to_string(scene.materials.size()) + " materials)");
    std::string name = "mesh-" + std::to_string(meshes.size()) + ".ply";
    size_t vertices = writePly(scene, triangles, staging / name);
    result.triangles += triangles.size();
    result.vertices += vertices;
    if (scene.materials[material].isEmissive()) {
      emitters.push_back({{"type", "area"},
                          {"mesh", meshes.size()},
                          {"radiance", materials[material]["emission"]}});
    }
    meshes.push_back({{"file", name},
                      {"material", material},
                      {"triangles", triangles.size()},
                      {"vertices", vertices}});
  }
  manifest["triangles"] = result.triangles;
  manifest["vertices"] = result.vertices;
  manifest["meshes"] = meshes;

  if (scene.sun && glm::length(scene.sun->radiance) > 0.0f) {
    // A delta light with the disc's irradiance: the disc's radiance times its solid angle,
    // 2 pi (1 - cos(half angle)), as the trace's sun sampling weighs it.
    double half = glm::radians(double(scene.sun->angularDiameterDegrees)) * 0.5;
    float solidAngle = float(2.0 * M_PI * (1.0 - std::cos(half)));
    emitters.push_back(
        {{"type", "directional"},
         {"direction", vec3(-glm::normalize(scene.sun->direction), source, "sun.direction")},
         {"irradiance", vec3(scene.sun->radiance * solidAngle, source, "sun.radiance")}});
  }
  if (scene.environment) {
    const EnvironmentMap& env = *scene.environment;
    glm::vec3 colour;
    if (env.path.empty() || isUniform(env, colour)) {
      if (env.path.empty() && !isUniform(env, colour)) colour = glm::vec3(1.0f);
      emitters.push_back(
          {{"type", "constant"},
           {"radiance", vec3(colour * env.intensity, source, "environment.intensity")}});
    } else {
      emitters.push_back({{"type", "envmap"},
                          {"file", std::filesystem::absolute(env.path).lexically_normal().string()},
                          {"scale", finite(env.intensity, source, "environment.intensity")},
                          {"rotationDegrees",
                           finite(env.rotationDegrees, source, "environment.rotationDegrees")}});
    }
  }
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    const PunctualLight& l = scene.lights[i];
    std::string at = "lights[" + std::to_string(i) + "] (" + l.name + ")";
    glm::vec3 intensity = l.color * l.intensity;
    if (l.type == LightType::Directional) {
      emitters.push_back({{"type", "directional"},
                          {"direction", vec3(l.direction, source, at + ".direction")},
                          {"irradiance", vec3(intensity, source, at + ".intensity")}});
    } else if (l.type == LightType::Point) {
      emitters.push_back({{"type", "point"},
                          {"position", vec3(l.position, source, at + ".position")},
                          {"intensity", vec3(intensity, source, at + ".intensity")}});
    } else {
      emitters.push_back({{"type", "spot"},
                          {"position", vec3(l.position, source, at + ".position")},
                          {"direction", vec3(l.direction, source, at + ".direction")},
                          {"intensity", vec3(intensity, source, at + ".intensity")},
                          {"cutoffDegrees",
                           glm::degrees(finite(l.outerConeAngle, source, at + ".outerConeAngle"))},
                          {"beamWidthDegrees", glm::degrees(finite(l.innerConeAngle, source,
                                                                   at + ".innerConeAngle"))}});
    }
  }
  result.meshes = meshes.size();
  result.emitters = emitters.size();
  manifest["emitters"] = emitters;
  writeFileAtomically(staging / "scene.json", manifest.dump(2) + "\n");
  return result;
}

// The mean linear colour of a material's emissive texture (1 without one, or when its texels
// were not loaded): an area emitter in the export is uniform, and this keeps its power.
glm::vec3 meanEmissiveTexture(const Scene& scene, const Material& m) {
  if (!m.emissiveTexture.valid() || size_t(m.emissiveTexture.texture) >= scene.textures.size())
    return glm::vec3(1.0f);
  const SceneTexture& t = scene.textures[m.emissiveTexture.texture];
  size_t texels = size_t(t.width) * t.height;
  if (texels == 0 || t.rgba8.size() < texels * 4) return glm::vec3(1.0f);
  auto decode = [&](uint8_t byte) {
    float c = byte / 255.0f;
    if (!t.srgb) return c;
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
  };
  glm::dvec3 sum(0.0);
  for (size_t i = 0; i < texels; ++i) {
    sum +=
        glm::dvec3(decode(t.rgba8[4 * i]), decode(t.rgba8[4 * i + 1]), decode(t.rgba8[4 * i + 2]));
  }
  return glm::vec3(sum / double(texels));
}

}  // namespace

PeerExport exportPeerScene(const Scene& scene, const std::filesystem::path& dir) {
  std::filesystem::path staging = dir;
  staging += ".tmp-" + std::to_string(::getpid());
  std::error_code ec;
  std::filesystem::remove_all(staging, ec);
  if (!std::filesystem::create_directories(staging, ec) && ec)
    throw Error(staging.string() + ": cannot create the export folder: " + ec.message());
  PeerExport result;
  try {
    result = writeExport(scene, staging);
  } catch (...) {
    // A failed export leaves the previous one, if any, as it was.
    std::filesystem::remove_all(staging, ec);
    throw;
  }
  std::filesystem::remove_all(dir, ec);
  std::filesystem::rename(staging, dir, ec);
  if (ec) throw Error(dir.string() + ": cannot move the export into place: " + ec.message());
  result.manifest = dir / "scene.json";
  return result;
}

namespace {

// Field access for parsePeerResult: each failure names the file and the JSON path.
struct Reader {
  const std::string& file;
  const OJson& at(const OJson& j, const std::string& path, const char* key) const {
    if (!j.is_object() || !j.contains(key))
      throw Error(file + ": " + path + (path.empty() ? "" : ".") + key + ": missing");
    return j[key];
  }
  double number(const OJson& j, const std::string& path, const char* key) const {
    const OJson& v = at(j, path, key);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0)
      throw Error(file + ": " + path + (path.empty() ? "" : ".") + key +
                  ": expected a non-negative number, got " + v.dump());
    return v.get<double>();
  }
  std::string string(const OJson& j, const std::string& path, const char* key) const {
    const OJson& v = at(j, path, key);
    if (!v.is_string())
      throw Error(file + ": " + path + (path.empty() ? "" : ".") + key +
                  ": expected a string, got " + v.dump());
    return v.get<std::string>();
  }
};

}  // namespace

PeerResult parsePeerResult(const std::string& text, const std::string& file) {
  OJson j = OJson::parse(text, nullptr, false);
  if (j.is_discarded()) throw Error(file + ": not valid JSON");
  if (!j.is_object()) throw Error(file + ": expected a JSON object");
  Reader r{file};
  PeerResult result;
  result.renderer = r.string(j, "", "renderer");
  result.variant = r.string(j, "", "variant");
  result.maxDepth = uint32_t(r.number(j, "", "max_depth"));
  result.rrDepth = uint32_t(r.number(j, "", "rr_depth"));
  result.loadSeconds = r.number(j, "", "load_s");
  const OJson& timings = r.at(j, "", "results");
  if (!timings.is_array() || timings.empty())
    throw Error(file + ": results: expected a non-empty array, got " + timings.dump());
  for (size_t i = 0; i < timings.size(); ++i) {
    std::string path = "results[" + std::to_string(i) + "]";
    const OJson& t = timings[i];
    PeerTiming timing;
    timing.width = uint32_t(r.number(t, path, "width"));
    timing.height = uint32_t(r.number(t, path, "height"));
    timing.spp = uint32_t(r.number(t, path, "spp"));
    timing.medianSeconds = r.number(t, path, "median_s");
    timing.warmupSeconds = r.number(t, path, "warmup_s");
    timing.samplesPerSecond = r.number(t, path, "samples_per_s");
    timing.cpuMedianSeconds = r.number(t, path, "cpu_median_s");
    timing.cameraRaysPerSecond = r.number(t, path, "camera_rays_per_s");
    timing.incoherentRaysPerSecond = r.number(t, path, "incoherent_rays_per_s");
    const OJson& seconds = r.at(t, path, "seconds");
    if (!seconds.is_array() || seconds.empty())
      throw Error(file + ": " + path + ".seconds: expected a non-empty array of render times");
    for (const OJson& s : seconds) {
      if (!s.is_number())
        throw Error(file + ": " + path + ".seconds: " + s.dump() + " is no number");
      timing.seconds.push_back(s.get<double>());
    }
    if (timing.width == 0 || timing.height == 0 || timing.spp == 0 || !(timing.medianSeconds > 0))
      throw Error(file + ": " + path + ": width, height, spp and median_s must be positive");
    result.timings.push_back(timing);
  }
  return result;
}

int exportScene(const std::string& sceneFile, const std::string& format,
                const std::string& outDir) {
  if (format != "mitsuba")
    throw Error("--format '" + format + "': the only export format is 'mitsuba'");
  // Textures are loaded for the emissive ones' mean; the rest carry factors only.
  Scene scene = loadScene(sceneFile);
  PeerExport e = exportPeerScene(scene, outDir);
  std::printf("%s: %zu triangles, %zu vertices in %zu meshes, %zu emitters\n",
              e.manifest.string().c_str(), e.triangles, e.vertices, e.meshes, e.emitters);
  return 0;
}

}  // namespace guidegraph::cli
