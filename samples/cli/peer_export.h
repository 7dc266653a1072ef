// The scene as a peer renderer reads it (`guidegraph export-scene --format mitsuba`, and the
// bench's `--peer mitsuba`): the loaded, flattened geometry as binary PLY meshes, one per used
// material, and a small JSON manifest (scene.json) with the camera, the materials as their
// factors (textures are not exported) and every light. scripts/mitsuba_peer.py turns the
// manifest into a Mitsuba 3 scene dict; docs/benchmarks.md lists what is approximated.
//
// Manifest (format "guidegraph-peer-scene", version 1):
//   { "format", "version", "source": scene file, "triangles", "vertices",
//     "camera": { "position", "target", "up", "verticalFovDegrees" },
//     "materials": [ { "name", "baseColor", "metallic", "roughness", "specular",
//                      "transmission", "ior", "emission", "doubleSided", "textured" } ],
//     "meshes": [ { "file", "material", "triangles", "vertices" } ],
//     "emitters": [ { "type": "area", "mesh", "radiance" }
//                 | { "type": "directional", "direction" (travel), "irradiance" }
//                 | { "type": "constant", "radiance" }
//                 | { "type": "envmap", "file", "scale", "rotationDegrees" }
//                 | { "type": "point", "position", "intensity" }
//                 | { "type": "spot", "position", "direction", "intensity",
//                     "cutoffDegrees", "beamWidthDegrees" } ] }
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace guidegraph {
struct Scene;
}

namespace guidegraph::cli {

struct PeerExport {
  std::filesystem::path manifest;  // <dir>/scene.json
  size_t meshes = 0, triangles = 0, vertices = 0, emitters = 0;
};

// Writes `dir` (replaced as a whole: the files go to a sibling folder that is renamed into
// place, so a reader never sees half an export). Throws guidegraph::Error naming the file and
// the field for what the format cannot carry (a non-finite factor, a camera without a field of
// view) and for I/O failures.
PeerExport exportPeerScene(const Scene& scene, const std::filesystem::path& dir);

// What scripts/mitsuba_peer.py measured for one image size.
struct PeerTiming {
  uint32_t width = 0, height = 0, spp = 0;
  double medianSeconds = 0;     // of the timed renders: Mitsuba's render only
  double warmupSeconds = 0;     // the first render, which JIT-compiles the kernels
  double samplesPerSecond = 0;  // width x height x spp / medianSeconds
  double cpuMedianSeconds = 0;  // CPU time of the process per timed render (all threads)
  // scene.ray_intersect alone on one camera ray per pixel, then one random ray from each hit
  double cameraRaysPerSecond = 0, incoherentRaysPerSecond = 0;
  std::vector<double> seconds;
};
struct PeerResult {
  std::string renderer;  // "mitsuba 3.6.4"
  std::string variant;   // "llvm_ad_rgb"
  uint32_t maxDepth = 0, rrDepth = 0;
  double loadSeconds = 0;  // scene load (BVH build), not in any timing
  std::vector<PeerTiming> timings;
};

// Parses the peer script's JSON; errors name `file` and the field ("results[0].median_s").
PeerResult parsePeerResult(const std::string& text, const std::string& file);

// Mitsuba's `max_depth` counts path segments from the camera (1: emitters seen directly), our
// `maxBounces` counts surface interactions after the first hit: maxBounces + 1. Its
// `rr_depth` is the depth at which roulette starts; ours begins after rouletteDepth bounces.
inline uint32_t mitsubaMaxDepth(uint32_t maxBounces) {
  return maxBounces + 1;
}
inline uint32_t mitsubaRrDepth(uint32_t rouletteDepth) {
  return rouletteDepth + 1;
}

// `guidegraph export-scene`: loads `sceneFile` and writes the export to `outDir`.
int exportScene(const std::string& sceneFile, const std::string& format, const std::string& outDir);

}  // namespace guidegraph::cli
