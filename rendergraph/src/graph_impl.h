// The compiled graph's state (Graph::Impl), shared by the files of its phases:
// graph_validate.cpp (passes, ports, edges, culling, order), graph_compile.cpp (resources,
// lifetimes, aliasing, pipelines), graph_execute.cpp (recording, barriers, timings) and
// graph.cpp (the public API: imports, parameters, resize, queries, DOT).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "guidegraph/error.h"
#include "guidegraph/graph.h"
#include "guidegraph/resource.h"

namespace guidegraph {

struct PhysicalTexture {
  Texture texture;
  VkDeviceMemory ownMemory = VK_NULL_HANDLE;  // null when bound into an alias slot
  VkMemoryRequirements requirements{};
};

// One logical resource: an output or internal port of an alive pass.
struct Resource {
  std::string key;  // "pass.port"
  PortDesc desc;
  size_t producer = 0;            // index into Impl::nodes
  int firstUse = 0, lastUse = 0;  // positions in execution order
  bool marked = false;            // graph output
  bool history = false;           // read next frame through a history edge
  bool transient = false;         // may alias
  // Textures: one, or two for history (written [frame % 2], read as previous [1 - that]).
  std::vector<PhysicalTexture> textures;
  int aliasSlot = -1;
  // Buffers: one, or two for history (written [frame % 2], read as previous [1 - that]).
  Buffer buffers[2];
  VkDeviceMemory bufferMemory[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};
  uint32_t width = 0, height = 0;
  // >= 0: backed by the host's resource bound to GraphDesc::imports[importIndex] (read by
  // passes, or written by the producer's port); the graph neither allocates nor destroys it.
  // With `history`, textures[1] is the graph's copy of the host's previous frame.
  int importIndex = -1;
};

struct Node {
  GraphDesc::Pass desc;
  std::unique_ptr<RenderPass> pass;
  Reflection reflection;
  bool alive = false;
  int order = -1;
  // Port name -> (resource index, reads previous frame's value).
  std::map<std::string, std::pair<size_t, bool>> inputs;
};

struct Graph::Impl {
  Device& device;
  PassRegistry& registry;
  ShaderLibrary& shaders;
  GraphOptions options;
  std::string file;
  std::vector<Node> nodes;
  std::vector<size_t> order;  // alive nodes in execution order
  std::vector<Resource> resources;
  std::map<std::string, size_t> resourceByKey;
  struct Slot {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    uint32_t typeBits = ~0u;
    int lastUse = -1;
  };
  std::vector<Slot> slots;
  // One timestamp pool per frame in flight; `pending`: written by a frame not yet read back.
  // Queries 2p, 2p + 1: the start and end of the pass at position p; then up to
  // kMaxStageMarks stage marks, listed per pool in `stageMarks` in the order written.
  std::vector<VkQueryPool> queryPools;
  std::vector<bool> queryPending;
  struct StageMark {
    size_t position;  // of the pass that marked it
    std::string name;
  };
  std::vector<std::vector<StageMark>> stageMarks;
  bool stageMarksDropped = false;  // warned once
  uint64_t recorded = 0;           // frames recorded since compile, picks the query pool
  size_t lastQuerySlot = 0;
  // Per import of the desc: the resource it backs (-1: unused by live passes), the usage its
  // ports need, and what the host bound.
  struct ImportState {
    std::string name;
    int resource = -1;
    bool written = false;
    VkImageUsageFlags requiredUsage = 0;
    uint64_t requiredBytes = 0;
    bool bound = false;
    ExternalTexture texture;
    ExternalBuffer buffer;
  };
  std::vector<ImportState> importStates;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  bool historyValid = false;
  MemoryReport memory;
  Buffer frameData;
  VkDeviceMemory frameDataMemory = VK_NULL_HANDLE;
  Camera camera, previousCamera;
  bool hasPreviousCamera = false;

  Impl(Device& d, PassRegistry& r, ShaderLibrary& s, const GraphOptions& o)
      : device(d), registry(r), shaders(s), options(o) {}
  ~Impl();

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(file + ": " + path + ": " + what);
  }
  Node& node(const std::string& name, const std::string& path);
  const PortDesc& port(Node& n, const std::string& portName, PortDirection want,
                       const std::string& path);
  void build(const GraphDesc& desc);
  void validateEdges(const GraphDesc& desc);
  void cull(const GraphDesc& desc);
  void sort(const GraphDesc& desc);
  void createResources(const GraphDesc& desc);
  void allocate();
  void compilePasses();
  void recordFrame(VkCommandBuffer cmd, uint64_t frame, FrameStart start = FrameStart::NewFrame);
  PortDesc importPort(const GraphDesc& desc, const std::string& name, const std::string& path);
  // An import's history copy is always textures[1]: the host's image is the current value.
  Texture& current(Resource& r, uint64_t frame) {
    return r.textures[r.history && r.importIndex < 0 ? frame % 2 : 0].texture;
  }
  Texture& previous(Resource& r, uint64_t frame) {
    return r.textures[r.importIndex >= 0 ? 1 : (frame + 1) % 2].texture;
  }
  // Buffer history is never an import's (validateEdges refuses it).
  Buffer& currentBuffer(Resource& r, uint64_t frame) {
    return r.buffers[r.history ? frame % 2 : 0];
  }
  Buffer& previousBuffer(Resource& r, uint64_t frame) {
    return r.buffers[r.history ? (frame + 1) % 2 : 0];
  }
};

}  // namespace guidegraph
