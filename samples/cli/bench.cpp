// `guidegraph bench`: what the unguided path tracer costs on each scene. GPU timestamps only
// (never wall clock), medians over the timed frames after a warm-up.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "commands.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"

namespace guidegraph::cli {
namespace {

// GPU time of the commands `record` writes, from two timestamps.
double gpuMs(Device& device, const std::function<void(VkCommandBuffer)>& record) {
  VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = 2;
  VkQueryPool pool = VK_NULL_HANDLE;
  vkCheck(vkCreateQueryPool(device.handle(), &info, nullptr, &pool), "vkCreateQueryPool");
  device.beginFrame();
  device.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdResetQueryPool(cmd, pool, 0, 2);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool, 0);
    record(cmd);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pool, 1);
  });
  uint64_t stamps[2] = {};
  vkGetQueryPoolResults(device.handle(), pool, 0, 2, sizeof stamps, stamps, sizeof(uint64_t),
                        VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
  vkDestroyQueryPool(device.handle(), pool, nullptr);
  return double(stamps[1] - stamps[0]) * device.timestampPeriodNs() * 1e-6;
}

struct RayRates {
  double cameraRaysPerSecond = 0, incoherentRaysPerSecond = 0;
};

RayRates measureRays(Device& device, ShaderLibrary& shaders, GpuScene& scene, uint32_t w,
                     uint32_t h, int repeats) {
  ComputeProgram program(device, shaders, "common/bench/rays.comp", scene.defines());
  HostBuffer hits(device, uint64_t(w) * h * 16);
  const Camera& c = scene.scene().camera;
  float tanHalf = std::tan(glm::radians(c.verticalFovDegrees) * 0.5f);
  glm::vec3 forward = glm::normalize(c.target - c.position);
  glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
  glm::vec3 up = glm::cross(right, forward);
  struct {
    glm::vec4 origin, forward, right, up;
    glm::uvec4 sizeMode;
  } constants{glm::vec4(c.position, 0),
              glm::vec4(forward, 0),
              glm::vec4(right * tanHalf * float(w) / float(h), 0),
              glm::vec4(up * tanHalf, 0),
              {w, h, 0, 0}};
  std::vector<double> camera, incoherent;
  uint64_t origins = 0;
  for (int r = 0; r < repeats + 1; ++r) {  // the first run warms up (shader JIT, caches)
    constants.sizeMode.z = 0;
    program.setConstants(constants);
    program.set("hits", hits.buffer());
    scene.bind(program);
    double ms = gpuMs(device, [&](VkCommandBuffer cmd) { program.dispatch(cmd, w, h); });
    origins = 0;
    const float* p = hits.view<float>().data();
    for (uint64_t i = 0; i < uint64_t(w) * h; ++i) origins += p[4 * i + 3] == 1.0f;
    constants.sizeMode.z = 1;
    constants.sizeMode.w = uint32_t(r);
    program.setConstants(constants);
    double msIncoherent = gpuMs(device, [&](VkCommandBuffer cmd) { program.dispatch(cmd, w, h); });
    if (r == 0) continue;
    camera.push_back(ms);
    incoherent.push_back(msIncoherent);
  }
  return {double(w) * h / (median(camera) * 1e-3), double(origins) / (median(incoherent) * 1e-3)};
}

}  // namespace

FrameTiming measureGraph(Device& device, PassRegistry& registry, ShaderLibrary& shaders,
                         GpuScene& scene, const GraphDesc& desc, uint32_t w, uint32_t h, int warmup,
                         int frames) {
  GraphOptions options;
  options.width = w;
  options.height = h;
  options.scene = &scene;
  Graph graph(device, registry, shaders, desc, options);
  std::vector<double> frame;
  std::vector<std::vector<double>> passes(graph.executionOrder().size());
  for (int f = 0; f < warmup + frames; ++f) {
    graph.execute();
    if (f < warmup) continue;
    frame.push_back(graph.lastFrameMs());
    for (size_t i = 0; i < passes.size(); ++i) passes[i].push_back(graph.lastTimings()[i].ms);
  }
  FrameTiming t;
  t.frameMs = median(frame);
  auto order = graph.executionOrder();
  for (size_t i = 0; i < order.size(); ++i) t.passMs.push_back({order[i], median(passes[i])});
  return t;
}

int bench(const CommonOptions& common, const BenchOptions& options) {
  Device device(deviceOptions(common));
  PassRegistry registry;
  loadPlugins(registry, common);
  auto shaders = ShaderLibrary::createDefault();
  GraphDesc graph = GraphDesc::load(graphsDir() + "/pt.json");
  GraphDesc guided = GraphDesc::load(graphsDir() + "/pg.json");
  std::vector<std::string> sizes = splitList(options.sizes);

  std::ostringstream md, csv;
  md << "# Unguided path tracer: cost per scene\n\n"
     << "Device: " << device.name() << ". GPU timestamps, median of " << options.frames
     << " frames after " << options.warmup << " warm-up frames; graph `graphs/pt.json` (1 spp, "
     << "maxBounces 4).\n\nRegenerate with:\n\n```\n"
     << options.commandLine << "\n```\n\n";
  csv << "scene,triangles,bvh_build_ms,size,frame_ms,gbuffer_ms,trace_ms,tonemap_ms,camera_mrays_s,"
         "incoherent_mrays_s\n";
  std::ostringstream frames, rays, permutations, guiding;
  guiding << "| scene | size | pt frame ms | pg frame ms | PG/PT | pg trace ms | reproject ms | "
             "train ms | pt trace ms |\n|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream guidingCsv;
  guidingCsv
      << "scene,size,pt_frame_ms,pg_frame_ms,pg_trace_ms,reproject_ms,train_ms,pt_trace_ms\n";
  frames << "| scene | size | frame ms | gbuffer ms | trace ms | tonemap ms "
            "|\n|---|---|---|---|---|---|\n";
  rays << "| scene | triangles | BVH build ms | camera Mrays/s | incoherent Mrays/s "
          "|\n|---|---|---|---|---|\n";

  for (const std::string& name : splitList(options.scenes)) {
    std::filesystem::path file = std::filesystem::path(options.sceneDir) / (name + ".scene.json");
    auto scene = std::make_shared<const Scene>(loadScene(file));
    GpuScene gpu(device, scene);
    RayRates r = measureRays(device, *shaders, gpu, 320, 180, options.frames);
    rays << "| " << name << " | " << scene->triangleCount() << " | " << gpu.bvhBuildSeconds() * 1e3
         << " | " << r.cameraRaysPerSecond * 1e-6 << " | " << r.incoherentRaysPerSecond * 1e-6
         << " |\n";
    for (const std::string& size : sizes) {
      auto [w, h] = parseSize(size, "--sizes");
      FrameTiming t = measureGraph(device, registry, *shaders, gpu, graph, w, h, options.warmup,
                                   options.frames);
      auto pass = [&](const std::string& n) {
        for (auto& [p, ms] : t.passMs) {
          if (p == n) return ms;
        }
        return 0.0;
      };
      frames << "| " << name << " | " << size << " | " << t.frameMs << " | " << pass("gbuffer")
             << " | " << pass("trace") << " | " << pass("tonemap") << " |\n";
      csv << name << "," << scene->triangleCount() << "," << gpu.bvhBuildSeconds() * 1e3 << ","
          << size << "," << t.frameMs << "," << pass("gbuffer") << "," << pass("trace") << ","
          << pass("tonemap") << "," << r.cameraRaysPerSecond * 1e-6 << ","
          << r.incoherentRaysPerSecond * 1e-6 << "\n";
      std::fprintf(stderr, "bench: %s %s: %.1f ms/frame\n", name.c_str(), size.c_str(), t.frameMs);
      if (options.guiding) {
        // The guided twin in the same run, timed once its mixtures have trained (16 frames),
        // since how often the lobe is sampled changes the trace's cost.
        FrameTiming g = measureGraph(device, registry, *shaders, gpu, guided, w, h,
                                     options.warmup + 16, options.frames);
        auto gpass = [&](const std::string& n) {
          for (auto& [p, ms] : g.passMs) {
            if (p == n) return ms;
          }
          return 0.0;
        };
        char row[256];
        std::snprintf(row, sizeof row,
                      "| %s | %s | %.2f | %.2f | %.3f | %.2f | %.2f | %.2f | %.2f |\n",
                      name.c_str(), size.c_str(), t.frameMs, g.frameMs, g.frameMs / t.frameMs,
                      gpass("trace"), gpass("reproject"), gpass("train"), pass("trace"));
        guiding << row;
        guidingCsv << name << "," << size << "," << t.frameMs << "," << g.frameMs << ","
                   << gpass("trace") << "," << gpass("reproject") << "," << gpass("train") << ","
                   << pass("trace") << "\n";
        std::fprintf(stderr, "bench: %s %s guided: %.1f ms/frame\n", name.c_str(), size.c_str(),
                     g.frameMs);
      }
    }
    if (name == "cornell-box") {
      // Shader permutations: the scene's own features against every feature compiled in.
      GpuScene forced(device, scene);
      forced.setForceAllFeatures(true);
      for (GpuScene* g : {&gpu, &forced}) {
        auto start = std::chrono::steady_clock::now();
        ShaderLibrary uncached(shaders->searchPaths(), "");
        ComputeProgram program(device, uncached, "GuidedPathTrace/GuidedPathTrace.comp",
                               g->defines());
        double compileMs =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
        FrameTiming t = measureGraph(device, registry, *shaders, *g, graph, 320, 180,
                                     options.warmup, options.frames);
        double trace = 0;
        for (auto& [p, ms] : t.passMs) trace = p == "trace" ? ms : trace;
        permutations << "| " << (g == &gpu ? "scene features" : "every feature forced on") << " | "
                     << g->defines().size() << " | " << compileMs << " | " << trace << " |\n";
      }
    }
  }
  md << "## Rays\n\nOne camera ray per pixel at 320x180 (closest hit), then one uniformly random "
        "ray from each hit point (incoherent, closest hit).\n\n"
     << rays.str() << "\n## Frame time per pass\n\n"
     << frames.str();
  if (!permutations.str().empty()) {
    md << "\n## Shader permutations (Cornell box, 320x180)\n\nThe trace shader compiled with only "
          "the effects the scene has, against every effect compiled in; compile time is glslang "
          "+ driver pipeline creation without the SPIR-V cache.\n\n"
       << "| build | feature defines | compile ms | trace ms |\n|---|---|---|---|\n"
       << permutations.str();
  }
  if (options.guiding) {
    md << "\n## Guiding overhead\n\n`graphs/pg.json` against its unguided twin `graphs/pt.json` "
          "in the same run, the guided graph timed after 16 training frames. PG/PT is the frame "
          "time ratio.\n\n"
       << guiding.str();
  }
  std::filesystem::path out(options.out);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  if (options.guiding) std::ofstream(out.string() + "-guiding.csv") << guidingCsv.str();
  std::ofstream(out.string() + ".md") << md.str();
  std::ofstream(out.string() + ".csv") << csv.str();
  std::fputs(md.str().c_str(), stdout);
  return reportValidation(device);
}

}  // namespace guidegraph::cli
