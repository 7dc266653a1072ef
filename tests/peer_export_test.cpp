// The scene export for a peer renderer (samples/cli/peer_export.h): what the Cornell box
// becomes (meshes, materials, emitters, camera), lights of every kind, errors that name the
// file and field, and a smoke run of the Mitsuba peer (scripts/mitsuba_peer.py) at 16x16.
#include "peer_export.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "test_common.h"

namespace guidegraph::test {
namespace {

using cli::exportPeerScene;
using nlohmann::json;

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The counts a PLY header declares, and whether the file's size is what they imply for our
// layout (6 floats per vertex, a count byte and 3 ints per face).
struct PlyHeader {
  size_t vertices = 0, faces = 0;
  bool sizeMatches = false;
};
PlyHeader readPlyHeader(const std::filesystem::path& file) {
  std::string bytes = readText(file);
  PlyHeader h;
  size_t end = bytes.find("end_header\n");
  if (bytes.rfind("ply\nformat binary_little_endian 1.0\n", 0) != 0 || end == std::string::npos)
    return h;
  std::istringstream header(bytes.substr(0, end));
  std::string line;
  while (std::getline(header, line)) {
    std::sscanf(line.c_str(), "element vertex %zu", &h.vertices);
    std::sscanf(line.c_str(), "element face %zu", &h.faces);
  }
  h.sizeMatches = bytes.size() == end + 11 + h.vertices * 24 + h.faces * 13;
  return h;
}

TEST(PeerExport, CornellBoxMeshesMaterialsEmittersCamera) {
  Scene scene = loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json");
  auto dir = tempDir("peer-export") / "cornell-box";
  cli::PeerExport e = exportPeerScene(scene, dir);
  ASSERT_TRUE(std::filesystem::exists(e.manifest));
  EXPECT_FALSE(std::filesystem::exists(dir.string() + ".tmp-" + std::to_string(::getpid())));
  json m = json::parse(readText(e.manifest));
  EXPECT_EQ(m["format"], "guidegraph-peer-scene");
  EXPECT_EQ(m["triangles"], scene.triangleCount());
  EXPECT_EQ(scene.triangleCount(), 32u);

  // Every triangle in exactly one mesh, each mesh one material, its PLY as declared.
  size_t triangles = 0, vertices = 0;
  std::set<uint32_t> materials;
  for (const json& mesh : m["meshes"]) {
    PlyHeader ply = readPlyHeader(dir / mesh["file"].get<std::string>());
    EXPECT_TRUE(ply.sizeMatches) << mesh["file"];
    EXPECT_EQ(ply.faces, mesh["triangles"].get<size_t>());
    EXPECT_EQ(ply.vertices, mesh["vertices"].get<size_t>());
    EXPECT_LE(ply.vertices, 3 * ply.faces);
    EXPECT_TRUE(materials.insert(mesh["material"].get<uint32_t>()).second);
    triangles += ply.faces;
    vertices += ply.vertices;
  }
  EXPECT_EQ(triangles, scene.triangleCount());
  EXPECT_EQ(m["vertices"], vertices);
  ASSERT_EQ(m["materials"].size(), scene.materials.size());
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Material& mat = scene.materials[i];
    const json& j = m["materials"][i];
    EXPECT_EQ(j["name"], mat.name);
    EXPECT_FLOAT_EQ(j["baseColor"][1].get<float>(), mat.baseColorFactor.g);
    EXPECT_FLOAT_EQ(j["roughness"].get<float>(), mat.roughnessFactor);
    EXPECT_FLOAT_EQ(j["metallic"].get<float>(), mat.metallicFactor);
  }

  // The box's only light: its emissive quad, as an area emitter on that material's mesh.
  ASSERT_EQ(m["emitters"].size(), 1u);
  const json& light = m["emitters"][0];
  EXPECT_EQ(light["type"], "area");
  const json& lightMesh = m["meshes"][light["mesh"].get<size_t>()];
  const Material& emissive = scene.materials[lightMesh["material"].get<size_t>()];
  EXPECT_TRUE(emissive.isEmissive());
  EXPECT_FLOAT_EQ(light["radiance"][0].get<float>(), emissive.emission().r);
  size_t emissiveTriangles = scene.emissiveTriangles.size();
  EXPECT_EQ(lightMesh["triangles"].get<size_t>(), emissiveTriangles);

  EXPECT_FLOAT_EQ(m["camera"]["verticalFovDegrees"].get<float>(), scene.camera.verticalFovDegrees);
  for (int k = 0; k < 3; ++k) {
    EXPECT_FLOAT_EQ(m["camera"]["position"][k].get<float>(), scene.camera.position[k]);
    EXPECT_FLOAT_EQ(m["camera"]["target"][k].get<float>(), scene.camera.target[k]);
  }
}

TEST(PeerExport, SunSkyAndPunctualLights) {
  Scene scene = loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json");
  scene.sun = Sun{{0.0f, 2.0f, 0.0f}, {100.0f, 50.0f, 25.0f}, 0.53f};
  EnvironmentMap sky;  // no file: the loader's neutral sky
  sky.intensity = 0.5f;
  scene.environment = sky;
  PunctualLight point;
  point.type = LightType::Point;
  point.position = {0.0f, 1.0f, 0.0f};
  point.color = {1.0f, 0.5f, 0.25f};
  point.intensity = 4.0f;
  PunctualLight spot = point;
  spot.type = LightType::Spot;
  spot.outerConeAngle = glm::radians(30.0f);
  spot.innerConeAngle = glm::radians(20.0f);
  scene.lights = {point, spot};
  cli::PeerExport e = exportPeerScene(scene, tempDir("peer-export-lights") / "lit");
  json m = json::parse(readText(e.manifest));
  std::map<std::string, json> byType;
  for (const json& emitter : m["emitters"]) byType[emitter["type"]] = emitter;
  EXPECT_EQ(m["emitters"].size(), 5u);  // area, sun, sky, point, spot
  ASSERT_TRUE(byType.count("directional"));
  // The light travels away from the sun; its irradiance is the disc's radiance x solid angle.
  EXPECT_FLOAT_EQ(byType["directional"]["direction"][1].get<float>(), -1.0f);
  double solidAngle = 2.0 * M_PI * (1.0 - std::cos(glm::radians(0.53) / 2.0));
  EXPECT_NEAR(byType["directional"]["irradiance"][0].get<double>(), 100.0 * solidAngle, 1e-6);
  ASSERT_TRUE(byType.count("constant"));
  EXPECT_FLOAT_EQ(byType["constant"]["radiance"][2].get<float>(), 0.5f);
  ASSERT_TRUE(byType.count("point"));
  EXPECT_FLOAT_EQ(byType["point"]["intensity"][1].get<float>(), 2.0f);
  ASSERT_TRUE(byType.count("spot"));
  EXPECT_NEAR(byType["spot"]["cutoffDegrees"].get<double>(), 30.0, 1e-4);
  EXPECT_NEAR(byType["spot"]["beamWidthDegrees"].get<double>(), 20.0, 1e-4);
}

TEST(PeerExport, ErrorsNameTheFileAndField) {
  Scene scene = loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json");
  auto dir = tempDir("peer-export-errors") / "box";
  exportPeerScene(scene, dir);
  scene.materials[1].roughnessFactor = std::nanf("");
  try {
    exportPeerScene(scene, dir);
    FAIL() << "a NaN roughness was exported";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("cornell-box.scene.json: materials[1] ("));
    EXPECT_THAT(error.what(), ::testing::HasSubstr(").roughness: not a finite number"));
  }
  // The failed export left the earlier one in place and no staging folder behind.
  EXPECT_TRUE(std::filesystem::exists(dir / "scene.json"));
  EXPECT_FALSE(std::filesystem::exists(dir.string() + ".tmp-" + std::to_string(::getpid())));
  scene = loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json");
  scene.camera.verticalFovDegrees = 180.0f;
  EXPECT_THROW(
      {
        try {
          exportPeerScene(scene, dir);
        } catch (const Error& error) {
          EXPECT_THAT(error.what(), ::testing::HasSubstr("camera.verticalFovDegrees"));
          throw;
        }
      },
      Error);
}

const char* kPeerResult = R"({"renderer": "mitsuba 3.6.4", "variant": "llvm_ad_rgb",
  "max_depth": 5, "rr_depth": 4, "load_s": 0.5,
  "results": [{"width": 16, "height": 16, "spp": 1, "warmup_s": 2.0, "seconds": [0.01, 0.02],
               "median_s": 0.015, "samples_per_s": 17066.7,
               "cpu_median_s": 0.02, "camera_rays_per_s": 2.5e6,
               "incoherent_rays_per_s": 1.5e6}]})";

TEST(PeerResult, ParsesAndNamesTheFileAndFieldOfAnError) {
  cli::PeerResult r = cli::parsePeerResult(kPeerResult, "peer.json");
  EXPECT_EQ(r.renderer, "mitsuba 3.6.4");
  EXPECT_EQ(r.maxDepth, 5u);
  ASSERT_EQ(r.timings.size(), 1u);
  EXPECT_EQ(r.timings[0].width, 16u);
  EXPECT_DOUBLE_EQ(r.timings[0].medianSeconds, 0.015);
  EXPECT_DOUBLE_EQ(r.timings[0].incoherentRaysPerSecond, 1.5e6);
  auto message = [](const std::string& text) {
    try {
      cli::parsePeerResult(text, "peer.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  json broken = json::parse(kPeerResult);
  broken["results"][0].erase("median_s");
  EXPECT_EQ(message(broken.dump()), "peer.json: results[0].median_s: missing");
  broken = json::parse(kPeerResult);
  broken["results"][0]["width"] = "wide";
  EXPECT_EQ(message(broken.dump()),
            "peer.json: results[0].width: expected a non-negative number, got \"wide\"");
  EXPECT_EQ(message("{"), "peer.json: not valid JSON");
  EXPECT_EQ(message(R"({"renderer": "m", "variant": "v", "max_depth": 5, "rr_depth": 4,
                        "load_s": 0, "results": []})"),
            "peer.json: results: expected a non-empty array, got []");
}

TEST(PeerResult, DepthMapsOurBouncesToMitsubaSegments) {
  // maxBounces 1 is direct light only: camera -> hit -> light, two segments.
  EXPECT_EQ(cli::mitsubaMaxDepth(1), 2u);
  EXPECT_EQ(cli::mitsubaMaxDepth(4), 5u);
  EXPECT_EQ(cli::mitsubaRrDepth(3), 4u);
}

// Runs `command`, returning its exit status and its output (stdout and stderr).
int run(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  output->clear();
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) output->append(buffer, n);
  return ::pclose(pipe);
}

TEST(MitsubaPeer, RendersTheCornellBoxAt16x16) {
  std::string python = (sourceDir() / ".venv" / "bin" / "python").string();
  std::string probe;
  if (!std::filesystem::exists(python) ||
      run("'" + python + "' -c 'import mitsuba'", &probe) != 0) {
    GTEST_SKIP() << "mitsuba is not installed in " << (sourceDir() / ".venv").string()
                 << " (run bash scripts/setup-python.sh): the Mitsuba peer is not tested";
  }
  Scene scene = loadScene(sourceDir() / "samples/scenes/cornell-box.scene.json");
  auto dir = tempDir("peer-mitsuba") / "cornell-box";
  exportPeerScene(scene, dir);
  std::string output;
  std::string command = "'" + python + "' '" + (sourceDir() / "scripts/mitsuba_peer.py").string() +
                        "' '" + dir.string() +
                        "' --sizes 16x16 --spp 1 --max-depth 5 --rr-depth 4 --renders 2 --out '" +
                        (dir / "result.json").string() + "'";
  ASSERT_EQ(run(command, &output), 0) << output;
  std::string text = readText(dir / "result.json");
  cli::PeerResult r = cli::parsePeerResult(text, "result.json");
  EXPECT_THAT(r.renderer, ::testing::StartsWith("mitsuba 3."));
  EXPECT_EQ(r.variant, "llvm_ad_rgb");
  EXPECT_EQ(r.maxDepth, 5u);
  ASSERT_EQ(r.timings.size(), 1u);
  const cli::PeerTiming& t = r.timings[0];
  EXPECT_EQ(t.width, 16u);
  EXPECT_EQ(t.height, 16u);
  EXPECT_EQ(t.spp, 1u);
  EXPECT_EQ(t.seconds.size(), 2u);
  EXPECT_NEAR(t.samplesPerSecond, 256.0 / t.medianSeconds, 1e-6 * t.samplesPerSecond);
  EXPECT_GT(t.cpuMedianSeconds, 0.0);
  EXPECT_GT(t.cameraRaysPerSecond, 0.0);
  EXPECT_GT(t.incoherentRaysPerSecond, 0.0);
  // The light reached the image: the export's emitter, camera and meshes fit together.
  json j = json::parse(text);
  double mean = 0;
  for (const json& v : j["results"][0]["mean_rgb"]) mean += v.get<double>();
  EXPECT_GT(mean, 0.01) << text;
  EXPECT_TRUE(std::isfinite(mean)) << text;

  // A manifest the script cannot use: it fails naming the file and the field.
  json manifest = json::parse(readText(dir / "scene.json"));
  manifest["meshes"][1].erase("file");
  std::ofstream(dir / "scene.json") << manifest.dump();
  EXPECT_NE(run(command, &output), 0);
  EXPECT_THAT(output,
              ::testing::HasSubstr((dir / "scene.json").string() + ": meshes[1].file: missing"));
}

}  // namespace
}  // namespace guidegraph::test
