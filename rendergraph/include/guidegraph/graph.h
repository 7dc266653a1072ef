// A render graph: parsed from JSON, compiled once (validation, order, culling, lifetimes,
// aliasing, history double-buffers) and executed per frame with automatic barriers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "guidegraph/camera.h"
#include "guidegraph/graph_desc.h"
#include "guidegraph/params.h"
#include "guidegraph/pass.h"
#include "guidegraph/shader.h"

namespace guidegraph {

class Device;
class PassRegistry;
class SceneResources;

struct GraphOptions {
  uint32_t width = 320;
  uint32_t height = 180;
  uint32_t seed = 0;
  ShaderDefines defines;
  bool aliasTransients = true;
  // The scene passes render (not owned, e.g. a GpuScene); null for graphs that need none.
  const SceneResources* scene = nullptr;
};

// A host image bound to a texture import for the frames recorded after the call. It must stay
// alive (and unchanged) until the GPU has finished those frames.
struct ExternalTexture {
  VkImage image = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;  // 2D, one mip level and one layer, of `format`
  Format format = Format::Unknown;    // must equal the import's format
  uint32_t width = 0, height = 0;     // must equal the import's size (scale x frame size)
  // The usage the image was created with: checked against the ports' uses (storage images,
  // attachments) when non-zero.
  VkImageUsageFlags usage = 0;
  // `entry`: the state the host's commands before the frame leave the image in (their layout,
  // stages and accesses); the graph's first use waits for them. `exit`: the state the graph
  // leaves it in at the end of the frame, made available to those stages and accesses. The
  // defaults are safe and slow: GENERAL layout, all commands, any memory access.
  ResourceState entry{VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT,
                      VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT};
  ResourceState exit = entry;
};

// A host buffer bound to a buffer import; the layout fields of entry and exit are ignored.
struct ExternalBuffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  uint64_t size = 0;  // at least what the connected ports declare
  ResourceState entry{VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT,
                      VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT};
  ResourceState exit = entry;
};

// A stage a pass marked with ExecuteContext::markStage.
struct StageTiming {
  std::string name;
  double ms = 0.0;
};

struct PassTiming {
  std::string pass;
  double ms = 0.0;
  std::vector<StageTiming> stages;  // in the order the pass marked them
};

// Stage marks one frame may hold over all its passes (ExecuteContext::markStage).
inline constexpr uint32_t kMaxStageMarks = 64;

struct MemoryReport {
  uint64_t bytesWithoutAliasing = 0;
  uint64_t bytesWithAliasing = 0;
  uint32_t transientTextures = 0;
  uint32_t aliasSlots = 0;
};

// Whether Graph::record() begins a new frame of the device's per-frame state.
enum class FrameStart { NewFrame, SameFrame };

class Graph {
 public:
  // Validates `desc` against the registry's schemas and reflections and builds everything.
  Graph(Device& device, PassRegistry& registry, ShaderLibrary& shaders, GraphDesc desc,
        const GraphOptions& options);
  ~Graph();
  Graph(const Graph&) = delete;
  Graph& operator=(const Graph&) = delete;

  // Records, submits and waits for one frame.
  void execute();
  // Records one frame into the host's command buffer and returns without submitting or
  // waiting (docs/embedding.md). `cmd` is a primary command buffer in the recording state,
  // outside any render pass, from a pool of the device's queue family; command buffers with
  // graph work must be submitted to that queue in the order they were recorded. Every import
  // must be bound. Before the call the GPU must have finished the frame recorded
  // Device::framesInFlight() record() calls earlier. Timings then lag by that many frames.
  // A host that records several graphs into one frame of its own (the viewer's split view)
  // passes FrameStart::SameFrame for all but the first, so that they count as one frame of
  // the device's per-frame state.
  void record(VkCommandBuffer cmd, FrameStart start = FrameStart::NewFrame);
  // Binds a host resource to an import of the graph; throws if the name, kind, format or size
  // do not match. Binding again (a new swapchain image, a resized target) replaces it.
  void bindImport(const std::string& name, const ExternalTexture& texture);
  void bindImport(const std::string& name, const ExternalBuffer& buffer);
  // The graph's imports, as declared.
  const std::vector<GraphDesc::Import>& imports() const { return desc_.imports; }
  // Rebuilds every resource and pipeline for a new frame size (parameters, camera and
  // bindings-to-be are kept; imports must be bound again at the new size; history restarts).
  // Waits for the device to be idle.
  void resize(uint32_t width, uint32_t height);
  uint32_t width() const;
  uint32_t height() const;
  // Sets a parameter of a pass, validated against its schema. A parameter marked `recompiles`
  // rebuilds the graph (as resize does) and returns true; others apply from the next frame.
  bool setParam(const std::string& pass, const std::string& param, const Json& value);
  // Starts over: history invalid and accumulation cleared on the next frame.
  void reset();
  // The seed of the next frames (GraphOptions::seed), without rebuilding. With reset(), the
  // frames that follow are those a graph built with this seed renders (`guidegraph test`
  // renders many seeds with one graph).
  void setSeed(uint32_t seed);
  uint32_t seed() const;
  // The camera of the next executed frame; the previous frame's camera is kept for motion
  // vectors. Defaults to the scene's camera.
  void setCamera(const Camera& camera);

  const GraphDesc& desc() const { return desc_; }
  // Pass names in execution order (culled passes excluded).
  std::vector<std::string> executionOrder() const;
  std::vector<std::string> culledPasses() const;
  MemoryReport memory() const;
  // GPU time per pass of the last executed frame.
  const std::vector<PassTiming>& lastTimings() const { return timings_; }
  double lastFrameMs() const { return frameMs_; }
  uint64_t frameIndex() const { return frame_; }

  // Marked outputs ("pass.port") and access to a resource by that name. A texture must be a
  // marked output, history or persistent (texture() refuses transient ones, whose memory
  // other textures share within a frame).
  std::vector<std::string> outputs() const;
  Texture& texture(const std::string& passDotPort);
  Buffer& buffer(const std::string& passDotPort);
  // True when "pass.port" names a buffer (false for a texture or an unknown name).
  bool isBuffer(const std::string& passDotPort) const;
  // True when "pass.port" names a texture of the compiled graph (outputs and internals).
  bool hasTexture(const std::string& passDotPort) const;
  RenderPass& pass(const std::string& name);
  // The camera the next frame renders with.
  const Camera& camera() const;

  // Graphviz DOT of the compiled graph (history edges dashed, culled passes grey).
  std::string dot() const;

 private:
  struct Impl;
  void build();
  void readTimings(bool wait);
  std::unique_ptr<Impl> impl_;
  GraphDesc desc_;
  std::vector<PassTiming> timings_;
  double frameMs_ = 0.0;
  uint64_t frame_ = 0;
};

}  // namespace guidegraph
