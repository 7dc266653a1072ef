// Compiling a GraphDesc (validation, culling, order, lifetimes, aliasing, history) and
// executing it per frame.
#include "guidegraph/graph.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#define GLM_FORCE_DEPTH_ZERO_TO_ONE
#include <glm/gtc/matrix_transform.hpp>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

namespace {

struct PhysicalTexture {
  Texture texture;
  VkDeviceMemory ownMemory = VK_NULL_HANDLE;  // null when bound into an alias slot
  VkMemoryRequirements requirements{};
};

}  // namespace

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
  std::vector<VkQueryPool> queryPools;
  std::vector<bool> queryPending;
  uint64_t recorded = 0;  // frames recorded since compile, picks the query pool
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

Graph::Impl::~Impl() {
  VkDevice dev = device.handle();
  vkDeviceWaitIdle(dev);
  nodes.clear();  // passes own pipelines that reference nothing below, but go first anyway
  for (Resource& r : resources) {
    for (PhysicalTexture& t : r.textures) {
      if (r.importIndex >= 0 && &t == &r.textures[0]) continue;  // the host's
      if (t.texture.view) vkDestroyImageView(dev, t.texture.view, nullptr);
      if (t.texture.image) vkDestroyImage(dev, t.texture.image, nullptr);
      if (t.ownMemory) vkFreeMemory(dev, t.ownMemory, nullptr);
    }
    for (int c = 0; c < 2; ++c) {
      if (r.buffers[c].buffer && r.importIndex < 0)
        vkDestroyBuffer(dev, r.buffers[c].buffer, nullptr);
      if (r.bufferMemory[c]) vkFreeMemory(dev, r.bufferMemory[c], nullptr);
    }
  }
  for (Slot& s : slots) {
    if (s.memory) vkFreeMemory(dev, s.memory, nullptr);
  }
  if (frameData.buffer) vkDestroyBuffer(dev, frameData.buffer, nullptr);
  if (frameDataMemory) vkFreeMemory(dev, frameDataMemory, nullptr);
  for (VkQueryPool pool : queryPools) vkDestroyQueryPool(dev, pool, nullptr);
  if (fence) vkDestroyFence(dev, fence, nullptr);
  if (cmd) vkFreeCommandBuffers(dev, device.commandPool(), 1, &cmd);
}

Node& Graph::Impl::node(const std::string& name, const std::string& path) {
  for (Node& n : nodes) {
    if (n.desc.name == name) return n;
  }
  std::string known;
  for (const Node& n : nodes) known += (known.empty() ? "" : ", ") + n.desc.name;
  fail(path, "no pass named '" + name + "' (passes are: " + known + ")");
}

const PortDesc& Graph::Impl::port(Node& n, const std::string& portName, PortDirection want,
                                  const std::string& path) {
  const PortDesc* p = n.reflection.find(portName);
  const char* wantName = want == PortDirection::Input ? "input" : "output";
  std::string known;
  for (const PortDesc& d : n.reflection.ports()) {
    if (d.direction == want) known += (known.empty() ? "" : ", ") + d.name;
  }
  if (!p || p->direction == PortDirection::Internal) {
    fail(path, "pass '" + n.desc.name + "' (" + n.desc.type + ") has no " + wantName + " '" +
                   portName + "' (its " + wantName + "s: " + (known.empty() ? "none" : known) +
                   ")");
  }
  if (p->direction != want) {
    fail(path, "'" + n.desc.name + "." + portName + "' is an " +
                   (want == PortDirection::Input ? "output" : "input") + "; expected an " +
                   wantName + " here (its " + wantName + "s: " + (known.empty() ? "none" : known) +
                   ")");
  }
  return *p;
}

void Graph::Impl::build(const GraphDesc& desc) {
  for (const GraphDesc::Pass& p : desc.passes) {
    if (!registry.find(p.type) && !registry.tryLoadPluginFor(p.type)) {
      std::string known;
      for (const PassInfo* info : registry.all()) known += (known.empty() ? "" : ", ") + info->type;
      fail(p.path + ".type", "unknown pass type '" + p.type + "' (registered: " +
                                 (known.empty() ? "none; is the plugin folder missing?" : known) +
                                 ")");
    }
    const ParamSchema& schema = registry.find(p.type)->schema;
    for (const auto& [key, value] : p.params.items()) {
      std::string problem = schema.check(key, value);
      if (!problem.empty()) fail(p.path + ".params." + key, problem);
    }
    Node n;
    n.desc = p;
    n.pass = registry.create(p.type, p.name, p.params);
    n.pass->reflect(n.reflection);
    for (const PortDesc& port : n.reflection.ports()) {
      if (port.direction != PortDirection::Input && port.kind == ResourceKind::Texture &&
          port.format == Format::Unknown) {
        throw Error(p.type + " declares " +
                    (port.direction == PortDirection::Output ? "output" : "internal") + " '" +
                    port.name + "' without a format (a bug in the pass)");
      }
    }
    nodes.push_back(std::move(n));
  }
}

namespace {

std::string sizeText(const PortDesc& p) {
  if (p.fixedWidth) return std::to_string(p.fixedWidth) + "x" + std::to_string(p.fixedHeight);
  std::ostringstream s;
  s << p.scale << "x the frame size";
  return s.str();
}

bool sameSize(const PortDesc& a, const PortDesc& b) {
  if (a.fixedWidth || b.fixedWidth)
    return a.fixedWidth == b.fixedWidth && a.fixedHeight == b.fixedHeight;
  return a.scale == b.scale;
}

}  // namespace

PortDesc Graph::Impl::importPort(const GraphDesc& desc, const std::string& name,
                                 const std::string& path) {
  const GraphDesc::Import* i = desc.findImport(name);
  if (!i) {
    std::string known;
    for (const auto& d : desc.imports) known += (known.empty() ? "" : ", ") + d.name;
    fail(path, "no import named '" + name + "' (" +
                   (known.empty() ? "the graph declares no imports" : "imports are: " + known) +
                   ")");
  }
  PortDesc p;
  p.name = name;
  p.direction = PortDirection::Output;
  p.kind = i->kind;
  p.format = i->format;
  p.scale = i->scale;
  return p;
}

void Graph::Impl::validateEdges(const GraphDesc& desc) {
  std::map<std::string, std::string> fedBy;           // "pass.input" -> path of the edge feeding it
  std::map<std::string, std::string> readImports;     // import -> first edge reading it
  std::map<std::string, std::string> writtenImports;  // import -> the edge writing it
  std::map<std::string, std::string> importWriters;   // "pass.output" -> import it writes
  auto check = [&](const GraphDesc::Edge& e, bool history) {
    bool fromImport = e.fromPass == kImportsPass, toImport = e.toPass == kImportsPass;
    if (fromImport && toImport) fail(e.path, "an edge cannot connect two imports");
    if (history && toImport) {
      fail(e.path, "a history edge cannot write an import; use an edge");
    }
    PortDesc fromImportPort, toImportPort;
    if (fromImport) fromImportPort = importPort(desc, e.fromPort, e.path + "[0]");
    if (toImport) toImportPort = importPort(desc, e.toPort, e.path + "[1]");
    const PortDesc& out = fromImport ? fromImportPort
                                     : port(node(e.fromPass, e.path + "[0]"), e.fromPort,
                                            PortDirection::Output, e.path + "[0]");
    const PortDesc& in = toImport ? toImportPort
                                  : port(node(e.toPass, e.path + "[1]"), e.toPort,
                                         PortDirection::Input, e.path + "[1]");
    std::string a = e.fromPass + "." + e.fromPort, b = e.toPass + "." + e.toPort;
    if (fromImport) {
      readImports.emplace(e.fromPort, e.path);
      auto w = writtenImports.find(e.fromPort);
      if (w != writtenImports.end())
        fail(e.path, "'" + a + "' is written by " + w->second + "; read that pass output instead");
    }
    if (toImport) {
      auto r = readImports.find(e.toPort);
      if (r != readImports.end())
        fail(e.path, "'" + b + "' is read by " + r->second +
                         "; an import is either read by passes or written by one");
      auto [it, inserted] = importWriters.emplace(a, b);
      if (!inserted)
        fail(e.path,
             "'" + a + "' already writes '" + it->second + "' (an output writes one import)");
      writtenImports.emplace(e.toPort, e.path);
      if (in.kind == ResourceKind::Texture && in.format != out.format) {
        fail(e.path, "format mismatch: '" + a + "' is " + std::string(formatName(out.format)) +
                         " but import '" + e.toPort + "' is " + std::string(formatName(in.format)));
      }
    }
    if (out.kind != in.kind) {
      fail(e.path, "'" + a + "' is a " +
                       (out.kind == ResourceKind::Texture ? "texture" : "buffer") + " but '" + b +
                       "' expects a " + (in.kind == ResourceKind::Texture ? "texture" : "buffer"));
    }
    if (in.kind == ResourceKind::Texture && in.format != Format::Unknown &&
        in.format != out.format) {
      fail(e.path, "format mismatch: '" + a + "' is " + std::string(formatName(out.format)) +
                       " but '" + b + "' expects " + std::string(formatName(in.format)));
    }
    if (in.kind == ResourceKind::Texture && in.layers != out.layers) {
      fail(e.path, "layer mismatch: '" + a + "' has " + std::to_string(out.layers) +
                       " array layers but '" + b + "' expects " + std::to_string(in.layers));
    }
    if (in.kind == ResourceKind::Texture && !sameSize(out, in)) {
      fail(e.path, "size mismatch: '" + a + "' is " + sizeText(out) + " but '" + b + "' expects " +
                       sizeText(in));
    }
    // An import's size is the host's, checked when it is bound.
    if (!fromImport && in.kind == ResourceKind::Buffer && (in.bytesPerPixel || in.fixedBytes) &&
        (in.bytesPerPixel != out.bytesPerPixel || in.fixedBytes != out.fixedBytes)) {
      fail(e.path, "size mismatch: buffer '" + a + "' has " + std::to_string(out.bytesPerPixel) +
                       " bytes per pixel + " + std::to_string(out.fixedBytes) + " but '" + b +
                       "' expects " + std::to_string(in.bytesPerPixel) + " + " +
                       std::to_string(in.fixedBytes));
    }
    if (history && fromImport && out.kind == ResourceKind::Buffer) {
      fail(e.path, "a history edge from an import carries a texture; '" + a + "' is a buffer");
    }
    auto [it, inserted] = fedBy.emplace(b, e.path);
    if (!inserted)
      fail(e.path,
           "input '" + b + "' is already fed by " + it->second + " (an input takes one edge)");
  };
  for (const auto& e : desc.edges) check(e, false);
  for (const auto& e : desc.history) check(e, true);
  for (const auto& e : desc.history) {
    auto w = importWriters.find(e.fromPass + "." + e.fromPort);
    if (w != importWriters.end())
      fail(e.path, "'" + w->first + "' writes '" + w->second +
                       "', so it cannot also be read through a history edge");
  }
  for (const auto& o : desc.outputs) {
    Node& n = node(o.pass, o.path);
    const PortDesc* p = n.reflection.find(o.port);
    if (!p || p->direction == PortDirection::Input) {
      std::string known;
      for (const PortDesc& d : n.reflection.ports()) {
        if (d.direction != PortDirection::Input) known += (known.empty() ? "" : ", ") + d.name;
      }
      fail(o.path, "pass '" + o.pass + "' (" + n.desc.type + ") has no output '" + o.port +
                       "' (its outputs: " + known + ")");
    }
  }
}

void Graph::Impl::cull(const GraphDesc& desc) {
  std::vector<size_t> work;
  auto index = [&](const std::string& name) {
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (nodes[i].desc.name == name) return i;
    }
    return size_t(0);
  };
  for (const auto& o : desc.outputs) work.push_back(index(o.pass));
  // A pass that writes into a host resource is needed like a marked output.
  for (const auto& e : desc.edges) {
    if (e.toPass == kImportsPass) work.push_back(index(e.fromPass));
  }
  if (work.empty()) fail("outputs", "the graph marks no outputs and writes no imports");
  while (!work.empty()) {
    size_t i = work.back();
    work.pop_back();
    if (nodes[i].alive) continue;
    nodes[i].alive = true;
    // A history edge makes its producer needed too: the consumer reads its last value.
    for (const auto* list : {&desc.edges, &desc.history}) {
      for (const auto& e : *list) {
        if (e.toPass != nodes[i].desc.name || e.fromPass == kImportsPass) continue;
        const PortDesc* port = nodes[i].reflection.find(e.toPort);
        if (port && port->ignored) continue;
        work.push_back(index(e.fromPass));
      }
    }
  }
  for (Node& n : nodes) {
    if (!n.alive) continue;
    for (const PortDesc& p : n.reflection.ports()) {
      if (p.direction != PortDirection::Input || p.optional || p.ignored) continue;
      bool connected = false;
      for (const auto* list : {&desc.edges, &desc.history}) {
        for (const auto& e : *list)
          connected = connected || (e.toPass == n.desc.name && e.toPort == p.name);
      }
      if (!connected) {
        fail(n.desc.path, "required input '" + p.name +
                              "' is not connected (expected an edge [\"<pass>.<output>\", \"" +
                              n.desc.name + "." + p.name + "\"] in edges or history)");
      }
    }
  }
}

void Graph::Impl::sort(const GraphDesc& desc) {
  std::map<std::string, size_t> indexOf;
  for (size_t i = 0; i < nodes.size(); ++i) indexOf[nodes[i].desc.name] = i;
  std::vector<std::vector<std::pair<size_t, std::string>>> next(nodes.size());
  std::vector<int> indegree(nodes.size(), 0);
  for (const auto& e : desc.edges) {
    if (e.fromPass == kImportsPass || e.toPass == kImportsPass) continue;
    size_t a = indexOf[e.fromPass], b = indexOf[e.toPass];
    if (!nodes[a].alive || !nodes[b].alive) continue;
    next[a].push_back({b, e.path});
    ++indegree[b];
  }
  // Kahn's algorithm, ties broken by declaration order so the order is stable and readable.
  std::vector<bool> done(nodes.size(), false);
  while (true) {
    int pick = -1;
    for (size_t i = 0; i < nodes.size() && pick < 0; ++i) {
      if (nodes[i].alive && !done[i] && indegree[i] == 0) pick = int(i);
    }
    if (pick < 0) break;
    done[size_t(pick)] = true;
    nodes[size_t(pick)].order = int(order.size());
    order.push_back(size_t(pick));
    for (auto& [b, path] : next[size_t(pick)]) --indegree[b];
  }
  size_t alive =
      size_t(std::count_if(nodes.begin(), nodes.end(), [](const Node& n) { return n.alive; }));
  if (order.size() == alive) return;

  // Walk forward from any node left over until a node repeats: that is the cycle.
  size_t start = 0;
  while (!nodes[start].alive || done[start]) ++start;
  std::vector<size_t> path{start};
  std::vector<std::string> edgePaths;
  std::map<size_t, size_t> seenAt{{start, 0}};
  while (true) {
    size_t cur = path.back();
    auto it = std::find_if(next[cur].begin(), next[cur].end(),
                           [&](const auto& p) { return !done[p.first]; });
    path.push_back(it->first);
    edgePaths.push_back(it->second);
    auto seen = seenAt.find(it->first);
    if (seen != seenAt.end()) {
      std::string names, edges;
      for (size_t i = seen->second; i < path.size(); ++i) {
        names += (names.empty() ? "" : " -> ") + nodes[path[i]].desc.name;
      }
      for (size_t i = seen->second; i < edgePaths.size(); ++i) {
        edges += (edges.empty() ? "" : ", ") + edgePaths[i];
      }
      fail("edges", "cycle " + names + " (" + edges +
                        "); to read a value from the previous frame, put that edge in \"history\"");
    }
    seenAt[it->first] = path.size() - 1;
  }
}

void Graph::Impl::createResources(const GraphDesc& desc) {
  std::set<std::string> marked, historySources;
  for (const auto& o : desc.outputs) marked.insert(o.pass + "." + o.port);
  for (const auto& e : desc.history) {
    // Only a consumer that runs needs the previous frame's copy.
    for (const Node& n : nodes) {
      if (n.desc.name == e.toPass && n.alive) historySources.insert(e.fromPass + "." + e.fromPort);
    }
  }

  for (size_t idx : order) {
    Node& n = nodes[idx];
    for (const PortDesc& p : n.reflection.ports()) {
      if (p.direction == PortDirection::Input) continue;
      Resource r;
      r.key = n.desc.name + "." + p.name;
      r.desc = p;
      r.producer = idx;
      r.firstUse = r.lastUse = n.order;
      r.marked = marked.count(r.key) > 0;
      r.history = historySources.count(r.key) > 0;
      bool persistentInternal = p.direction == PortDirection::Internal && p.persistent;
      r.transient = options.aliasTransients && p.kind == ResourceKind::Texture && !r.marked &&
                    !r.history && !persistentInternal;
      if (p.fixedWidth) {
        r.width = p.fixedWidth;
        r.height = p.fixedHeight;
      } else {
        r.width = std::max(1u, uint32_t(std::lround(options.width * p.scale)));
        r.height = std::max(1u, uint32_t(std::lround(options.height * p.scale)));
      }
      resourceByKey[r.key] = resources.size();
      resources.push_back(std::move(r));
    }
  }
  // Imports read by passes: resources the host provides, in use from the frame's start.
  importStates.assign(desc.imports.size(), {});
  for (size_t i = 0; i < desc.imports.size(); ++i) importStates[i].name = desc.imports[i].name;
  auto usageOf = [](const PortDesc& p) -> VkImageUsageFlags {
    switch (p.use) {
      case TextureUse::Storage:
        return VK_IMAGE_USAGE_STORAGE_BIT;
      case TextureUse::Sampled:
        return VK_IMAGE_USAGE_SAMPLED_BIT;
      case TextureUse::ColorAttachment:
        return VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
      case TextureUse::DepthAttachment:
        return VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
    }
    return 0;
  };
  for (const auto* list : {&desc.edges, &desc.history}) {
    for (const auto& e : *list) {
      if (e.fromPass != kImportsPass) continue;
      Node& to = *std::find_if(nodes.begin(), nodes.end(),
                               [&](const Node& x) { return x.desc.name == e.toPass; });
      const PortDesc* in = to.reflection.find(e.toPort);
      if (!to.alive || in->ignored) continue;
      size_t i = size_t(desc.findImport(e.fromPort) - desc.imports.data());
      ImportState& state = importStates[i];
      if (state.resource < 0) {
        Resource r;
        r.key = std::string(kImportsPass) + "." + e.fromPort;
        r.desc = importPort(desc, e.fromPort, e.path);
        r.producer = nodes.size();
        r.firstUse = r.lastUse = 0;
        r.importIndex = int(i);
        r.width = std::max(1u, uint32_t(std::lround(options.width * r.desc.scale)));
        r.height = std::max(1u, uint32_t(std::lround(options.height * r.desc.scale)));
        state.resource = int(resources.size());
        resourceByKey[r.key] = resources.size();
        resources.push_back(std::move(r));
      }
      Resource& r = resources[size_t(state.resource)];
      if (list == &desc.history) r.history = true;
      if (in->kind == ResourceKind::Texture) {
        state.requiredUsage |= usageOf(*in);
        if (r.history) state.requiredUsage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
      }
      state.requiredBytes = std::max(
          state.requiredBytes, in->bytesPerPixel * options.width * options.height + in->fixedBytes);
    }
  }
  // Imports written by a pass output: that output's resource is the host's.
  for (const auto& e : desc.edges) {
    if (e.toPass != kImportsPass) continue;
    size_t i = size_t(desc.findImport(e.toPort) - desc.imports.data());
    ImportState& state = importStates[i];
    size_t index = resourceByKey.at(e.fromPass + "." + e.fromPort);
    Resource& r = resources[index];
    r.importIndex = int(i);
    r.transient = false;
    state.resource = int(index);
    state.written = true;
    if (r.desc.kind == ResourceKind::Texture) state.requiredUsage |= usageOf(r.desc);
    state.requiredBytes = r.desc.bytesPerPixel * options.width * options.height + r.desc.fixedBytes;
    resourceByKey[std::string(kImportsPass) + "." + e.toPort] = index;
  }

  auto bind = [&](const GraphDesc::Edge& e, bool previousFrame) {
    if (e.toPass == kImportsPass) return;
    Node& to = nodes[size_t(std::find_if(nodes.begin(), nodes.end(),
                                         [&](const Node& x) { return x.desc.name == e.toPass; }) -
                            nodes.begin())];
    if (!to.alive) return;
    auto found = resourceByKey.find(e.fromPass + "." + e.fromPort);
    if (found == resourceByKey.end()) return;  // an ignored input whose producer was culled
    size_t r = found->second;
    to.inputs[e.toPort] = {r, previousFrame};
    if (!previousFrame) resources[r].lastUse = std::max(resources[r].lastUse, to.order);
  };
  for (const auto& e : desc.edges) bind(e, false);
  for (const auto& e : desc.history) bind(e, true);
  for (Resource& r : resources) {
    // Read back after the frame, or handed to the host.
    if (r.marked || r.importIndex >= 0) r.lastUse = int(order.size());
  }
}

void Graph::Impl::allocate() {
  VkDevice dev = device.handle();
  // Sizes are checked against the device before anything is allocated, so a frame size too
  // large for it fails naming the size and the resource rather than inside Vulkan.
  const std::string frame =
      file + ": frame size " + std::to_string(options.width) + "x" + std::to_string(options.height);
  const uint32_t maxSide = device.properties().limits.maxImageDimension2D;
  for (const Resource& r : resources) {
    if (r.desc.kind == ResourceKind::Texture && (r.width > maxSide || r.height > maxSide))
      throw Error(frame + ": texture '" + r.key + "' would be " + std::to_string(r.width) + "x" +
                  std::to_string(r.height) + ", over " + device.name() + "'s limit of " +
                  std::to_string(maxSide) + " per side (maxImageDimension2D)");
  }
  uint64_t planned = 0;  // device-local bytes so far, against the heap
  auto checked = [&](const VkMemoryRequirements& req, const std::string& what) {
    device.checkAllocation(req.size, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                           frame + ": " + what);
    planned += req.size;
    device.checkAllocation(planned, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                           frame + ": the graph's resources up to " + what);
    return device.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  };
  for (Resource& r : resources) {
    if (r.desc.kind == ResourceKind::Buffer && r.importIndex >= 0) {
      r.buffers[0].name = r.key;  // the host's, bound at each recorded frame
      continue;
    }
    if (r.desc.kind == ResourceKind::Buffer) {
      uint64_t bytes = r.desc.bytesPerPixel * options.width * options.height + r.desc.fixedBytes;
      for (int c = 0; c < (r.history ? 2 : 1); ++c) {
        Buffer& b = r.buffers[c];
        b.name = r.key + (r.history ? (c ? "#1" : "#0") : "");
        b.size = std::max<uint64_t>(bytes, 16);
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = b.size;
        info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                     VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        vkCheck(vkCreateBuffer(dev, &info, nullptr, &b.buffer), "vkCreateBuffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(dev, b.buffer, &req);
        r.bufferMemory[c] = checked(req, "buffer '" + b.name + "'");
        vkBindBufferMemory(dev, b.buffer, r.bufferMemory[c], 0);
        memory.bytesWithoutAliasing += req.size;
        memory.bytesWithAliasing += req.size;
      }
      continue;
    }
    if (r.importIndex >= 0) {
      // The host's image is filled in from its binding at each recorded frame.
      r.textures.resize(1);
      r.textures[0].texture.name = r.key;
      r.textures[0].texture.format = r.desc.format;
      r.textures[0].texture.width = r.width;
      r.textures[0].texture.height = r.height;
      if (!r.history) continue;
      // Else the graph's copy of the previous frame follows as textures[1].
    }
    VkFormat vkFormat = toVkFormat(r.desc.format);
    VkFormatProperties props;
    vkGetPhysicalDeviceFormatProperties(device.physicalDevice(), vkFormat, &props);
    VkFormatFeatureFlags features = props.optimalTilingFeatures;
    VkImageUsageFlags usage = VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if (features & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT) usage |= VK_IMAGE_USAGE_STORAGE_BIT;
    if (features & VK_FORMAT_FEATURE_SAMPLED_IMAGE_BIT) usage |= VK_IMAGE_USAGE_SAMPLED_BIT;
    if (features & VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT)
      usage |= VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
    if (features & VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT) {
      usage |= VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
    }
    VkImageFormatProperties limits{};
    if (vkGetPhysicalDeviceImageFormatProperties(device.physicalDevice(), vkFormat,
                                                 VK_IMAGE_TYPE_2D, VK_IMAGE_TILING_OPTIMAL, usage,
                                                 0, &limits) == VK_SUCCESS) {
      uint64_t bytes = uint64_t(r.width) * r.height * r.desc.layers * bytesPerTexel(r.desc.format);
      if (r.width > limits.maxExtent.width || r.height > limits.maxExtent.height ||
          bytes > limits.maxResourceSize)
        throw Error(frame + ": texture '" + r.key + "' (" + std::to_string(r.width) + "x" +
                    std::to_string(r.height) + " " + std::string(formatName(r.desc.format)) + ", " +
                    std::to_string(bytes >> 20) + " MiB) is over what " + device.name() +
                    " allows for that format (" + std::to_string(limits.maxExtent.width) + "x" +
                    std::to_string(limits.maxExtent.height) + ", " +
                    std::to_string(limits.maxResourceSize >> 20) + " MiB)");
    }
    size_t copies = r.history ? 2 : 1;
    r.textures.resize(copies);
    for (size_t c = r.importIndex >= 0 ? 1 : 0; c < copies; ++c) {
      PhysicalTexture& t = r.textures[c];
      t.texture.name = r.key + (r.history ? (c ? "#1" : "#0") : "");
      t.texture.format = r.desc.format;
      t.texture.width = r.width;
      t.texture.height = r.height;
      t.texture.layers = r.desc.layers;
      t.texture.usage = usage;
      VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
      info.imageType = VK_IMAGE_TYPE_2D;
      info.format = vkFormat;
      info.extent = {r.width, r.height, 1};
      info.mipLevels = 1;
      info.arrayLayers = r.desc.layers;
      info.samples = VK_SAMPLE_COUNT_1_BIT;
      info.tiling = VK_IMAGE_TILING_OPTIMAL;
      info.usage = usage;
      info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
      vkCheck(vkCreateImage(dev, &info, nullptr, &t.texture.image), "vkCreateImage");
      vkGetImageMemoryRequirements(dev, t.texture.image, &t.requirements);
      memory.bytesWithoutAliasing += t.requirements.size;
    }
  }

  // Greedy interval colouring: a transient texture reuses the first slot whose last user ran
  // before its first use and whose memory types fit.
  std::vector<Resource*> transients;
  for (Resource& r : resources) {
    if (r.transient) transients.push_back(&r);
  }
  std::stable_sort(transients.begin(), transients.end(),
                   [](const Resource* a, const Resource* b) { return a->firstUse < b->firstUse; });
  for (Resource* r : transients) {
    const VkMemoryRequirements& req = r->textures[0].requirements;
    int chosen = -1;
    for (size_t s = 0; s < slots.size() && chosen < 0; ++s) {
      if (slots[s].lastUse < r->firstUse && (slots[s].typeBits & req.memoryTypeBits))
        chosen = int(s);
    }
    if (chosen < 0) {
      chosen = int(slots.size());
      slots.push_back({});
    }
    Slot& slot = slots[size_t(chosen)];
    VkDeviceSize aligned = (req.size + req.alignment - 1) / req.alignment * req.alignment;
    slot.size = std::max(slot.size, aligned);
    slot.typeBits &= req.memoryTypeBits;
    slot.lastUse = r->lastUse;
    r->aliasSlot = chosen;
  }
  for (Slot& slot : slots) {
    VkMemoryRequirements req{slot.size, 256, slot.typeBits};
    slot.memory = checked(req, "an aliased texture slot");
    memory.bytesWithAliasing += slot.size;
  }
  memory.transientTextures = uint32_t(transients.size());
  memory.aliasSlots = uint32_t(slots.size());

  for (Resource& r : resources) {
    for (PhysicalTexture& t : r.textures) {
      if (!t.texture.image) continue;  // an import's host image
      if (r.aliasSlot >= 0) {
        vkCheck(vkBindImageMemory(dev, t.texture.image, slots[size_t(r.aliasSlot)].memory, 0),
                "vkBindImageMemory (aliased)");
      } else {
        t.ownMemory = checked(t.requirements, "texture '" + t.texture.name + "'");
        vkCheck(vkBindImageMemory(dev, t.texture.image, t.ownMemory, 0), "vkBindImageMemory");
        memory.bytesWithAliasing += t.requirements.size;
      }
      VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
      view.image = t.texture.image;
      view.viewType = t.texture.layers > 1 ? VK_IMAGE_VIEW_TYPE_2D_ARRAY : VK_IMAGE_VIEW_TYPE_2D;
      view.format = toVkFormat(t.texture.format);
      view.subresourceRange = {t.texture.aspect(), 0, 1, 0, t.texture.layers};
      vkCheck(vkCreateImageView(dev, &view, nullptr, &t.texture.view), "vkCreateImageView");
    }
  }
}

void Graph::Impl::compilePasses() {
  for (size_t idx : order) {
    Node& n = nodes[idx];
    ShaderDefines defines = options.defines;
    if (options.scene) {
      for (const auto& [name, value] : options.scene->defines()) defines[name] = value;
    }
    CompileContext ctx{device, shaders, options.width, options.height, options.scene, defines, {}};
    for (const PortDesc& p : n.reflection.ports()) {
      if (p.direction != PortDirection::Input) continue;
      auto it = n.inputs.find(p.name);
      ctx.inputFormats.push_back({p.name, it == n.inputs.end()
                                              ? Format::Unknown
                                              : resources[it->second.first].desc.format});
    }
    try {
      n.pass->compile(ctx);
    } catch (const Error& e) {
      throw Error(file + ": " + n.desc.path + " (" + n.desc.type + "): " + e.what());
    }
  }
  if (!order.empty() && device.timestampPeriodNs() > 0) {
    VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    info.queryCount = uint32_t(order.size() * 2);
    queryPools.resize(device.framesInFlight());
    queryPending.assign(queryPools.size(), false);
    for (VkQueryPool& pool : queryPools) {
      vkCheck(vkCreateQueryPool(device.handle(), &info, nullptr, &pool), "vkCreateQueryPool");
    }
  }
  VkBufferCreateInfo frameInfo{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  frameInfo.size = sizeof(FrameData);
  frameInfo.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  vkCheck(vkCreateBuffer(device.handle(), &frameInfo, nullptr, &frameData.buffer),
          "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device.handle(), frameData.buffer, &req);
  frameDataMemory = device.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  vkBindBufferMemory(device.handle(), frameData.buffer, frameDataMemory, 0);
  frameData.name = "frameData";
  frameData.size = sizeof(FrameData);
  if (options.scene) camera = options.scene->scene().camera;

  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = device.commandPool();
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  vkCheck(vkAllocateCommandBuffers(device.handle(), &alloc, &cmd), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fenceInfo{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vkCheck(vkCreateFence(device.handle(), &fenceInfo, nullptr, &fence), "vkCreateFence");
}

Graph::Graph(Device& device, PassRegistry& registry, ShaderLibrary& shaders, GraphDesc desc,
             const GraphOptions& options)
    : impl_(std::make_unique<Impl>(device, registry, shaders, options)), desc_(std::move(desc)) {
  build();
}

void Graph::build() {
  const GraphOptions& options = impl_->options;
  impl_->file = desc_.file.empty() ? "<graph>" : desc_.file;
  if (options.width == 0 || options.height == 0) throw Error("graph size must be at least 1x1");
  impl_->build(desc_);
  impl_->validateEdges(desc_);
  impl_->cull(desc_);
  impl_->sort(desc_);
  impl_->createResources(desc_);
  impl_->allocate();
  impl_->compilePasses();
}

Graph::~Graph() = default;

glm::mat4 viewProjectionMatrix(const Camera& camera, float aspect) {
  // The image's aspect wins over a camera's stored one (glTF's aspectRatio is a hint), so a
  // square camera renders undistorted at any size. Reversed-Z with an infinite far plane:
  // depth = near / distance, so float depth keeps its precision far away, where a standard
  // projection makes nearby layers (the shader ball's shells) fight.
  float f = 1.0f / std::tan(glm::radians(camera.verticalFovDegrees) * 0.5f);
  glm::mat4 projection(0.0f);
  projection[0][0] = f / aspect;
  projection[1][1] = f;
  projection[2][3] = -1.0f;
  projection[3][2] = camera.zNear;
  return projection * camera.viewMatrix();
}

void Graph::setCamera(const Camera& camera) {
  impl_->camera = camera;
}

void Graph::reset() {
  impl_->historyValid = false;
  impl_->hasPreviousCamera = false;
  frame_ = 0;
  for (Node& n : impl_->nodes) n.pass->reset();
}

namespace {

// A barrier from wherever the graph left a host resource to the state the host asked for. It
// is recorded even between reads, so the host's next write also waits for the graph's reads.
void exitBarrier(VkCommandBuffer cmd, Texture* texture, Buffer* buffer, const ResourceState& exit) {
  ResourceState& prev = texture ? texture->state : buffer->state;
  VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  VkImageMemoryBarrier2 image{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  VkBufferMemoryBarrier2 buf{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
  constexpr VkAccessFlags2 kWrites =
      VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT |
      VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
      VK_ACCESS_2_HOST_WRITE_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT;
  VkPipelineStageFlags2 srcStage = prev.stage ? prev.stage : VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT;
  if (texture) {
    image.srcStageMask = srcStage;
    image.srcAccessMask = prev.access & kWrites;
    image.dstStageMask = exit.stage;
    image.dstAccessMask = exit.access;
    image.oldLayout = prev.layout;
    image.newLayout = exit.layout;
    image.srcQueueFamilyIndex = image.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    image.image = texture->image;
    image.subresourceRange = {texture->aspect(), 0, 1, 0, texture->layers};
    dependency.imageMemoryBarrierCount = 1;
    dependency.pImageMemoryBarriers = &image;
  } else {
    buf.srcStageMask = srcStage;
    buf.srcAccessMask = prev.access & kWrites;
    buf.dstStageMask = exit.stage;
    buf.dstAccessMask = exit.access;
    buf.srcQueueFamilyIndex = buf.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    buf.buffer = buffer->buffer;
    buf.size = VK_WHOLE_SIZE;
    dependency.bufferMemoryBarrierCount = 1;
    dependency.pBufferMemoryBarriers = &buf;
  }
  vkCmdPipelineBarrier2(cmd, &dependency);
  prev = exit;
}

}  // namespace

void Graph::Impl::recordFrame(VkCommandBuffer cmd, uint64_t frame, FrameStart start) {
  Impl& g = *this;
  // Host resources: take this frame's bindings and start from the state the host left them in.
  for (size_t i = 0; i < g.importStates.size(); ++i) {
    ImportState& state = g.importStates[i];
    if (state.resource < 0) continue;
    if (!state.bound) {
      throw Error(g.file + ": import '" + state.name +
                  "' is not bound (call Graph::bindImport before record or execute)");
    }
    Resource& r = g.resources[size_t(state.resource)];
    if (r.desc.kind == ResourceKind::Texture) {
      Texture& t = r.textures[0].texture;
      t.image = state.texture.image;
      t.view = state.texture.view;
      t.usage = state.texture.usage;
      t.state = state.texture.entry;
    } else {
      r.buffers[0].buffer = state.buffer.buffer;
      r.buffers[0].size = state.buffer.size;
      r.buffers[0].state = state.buffer.entry;
    }
  }
  if (start == FrameStart::NewFrame) g.device.beginFrame();
  VkQueryPool queries = VK_NULL_HANDLE;
  if (!g.queryPools.empty()) {
    g.lastQuerySlot = size_t(g.recorded % g.queryPools.size());
    queries = g.queryPools[g.lastQuerySlot];
    vkCmdResetQueryPool(cmd, queries, 0, uint32_t(g.order.size() * 2));
    g.queryPending[g.lastQuerySlot] = true;
  }
  ++g.recorded;
  bool firstFrame = !g.historyValid;
  {
    // This frame's cameras, for every pass that binds "frameData".
    float aspect = float(g.options.width) / float(g.options.height);
    const Camera& c = g.camera;
    const Camera& p = g.hasPreviousCamera ? g.previousCamera : g.camera;
    float tanHalf = std::tan(glm::radians(c.verticalFovDegrees) * 0.5f);
    float a = aspect;
    glm::vec3 forward = glm::normalize(c.target - c.position);
    glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
    glm::vec3 up = glm::cross(right, forward);
    FrameData data{};
    data.viewProjection = viewProjectionMatrix(c, aspect);
    data.previousViewProjection = viewProjectionMatrix(p, aspect);
    data.cameraPosition = glm::vec4(c.position, tanHalf);
    data.cameraForward = glm::vec4(forward, 0.0f);
    data.cameraRight = glm::vec4(right * a * tanHalf, 0.0f);
    data.cameraUp = glm::vec4(up * tanHalf, 0.0f);
    data.previousCameraPosition = glm::vec4(p.position, 0.0f);
    data.frameInfo = {g.options.width, g.options.height, uint32_t(frame), g.options.seed};
    data.depthRange = {c.zNear, 0.0f, 0.0f, 0.0f};
    transitionBuffer(cmd, g.frameData, transferDestination());
    vkCmdUpdateBuffer(cmd, g.frameData.buffer, 0, sizeof data, &data);
    transitionBuffer(cmd, g.frameData, shaderReadAnyStage());
  }
  if (firstFrame) {
    // History starts cleared: a pass reading it sees zeros and is told it is invalid.
    for (Resource& r : g.resources) {
      if (!r.history) continue;
      if (r.desc.kind == ResourceKind::Buffer) {
        Buffer& prev = g.previousBuffer(r, frame);
        transitionBuffer(cmd, prev, transferDestination());
        vkCmdFillBuffer(cmd, prev.buffer, 0, VK_WHOLE_SIZE, 0u);
        continue;
      }
      Texture& prev = g.previous(r, frame);
      transitionTexture(cmd, prev, transferDestination(), true);
      VkClearColorValue zero{};
      VkImageSubresourceRange range{prev.aspect(), 0, 1, 0, prev.layers};
      vkCmdClearColorImage(cmd, prev.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1, &range);
    }
  }

  for (size_t position = 0; position < g.order.size(); ++position) {
    Node& n = g.nodes[g.order[position]];
    ExecuteContext ctx;
    ctx.cmd = cmd;
    ctx.frame = frame;
    ctx.seed = g.options.seed;
    ctx.width = g.options.width;
    ctx.height = g.options.height;
    ctx.reset_ = firstFrame;
    ctx.scene = g.options.scene;
    ctx.frameData = &g.frameData;
    for (const PortDesc& p : n.reflection.ports()) {
      ExecuteContext::Binding b;
      b.port = p.name;
      Resource* r = nullptr;
      bool previousFrame = false;
      if (p.direction == PortDirection::Input) {
        auto it = n.inputs.find(p.name);
        if (it == n.inputs.end()) continue;  // optional and unconnected
        r = &g.resources[it->second.first];
        previousFrame = it->second.second;
        b.historyValid = !(previousFrame && firstFrame);
      } else {
        r = &g.resources[g.resourceByKey.at(n.desc.name + "." + p.name)];
      }
      if (r->desc.kind == ResourceKind::Buffer) {
        b.buffer = previousFrame ? &g.previousBuffer(*r, frame) : &g.currentBuffer(*r, frame);
      } else {
        b.texture = previousFrame ? &g.previous(*r, frame) : &g.current(*r, frame);
        // Attachments must be in their layout before the pass begins rendering; compute
        // uses are prepared per dispatch by ComputeProgram. An aliased texture's old contents
        // belong to another resource: drop them on the producer's first touch each frame.
        if (p.direction != PortDirection::Input) {
          bool discard = r->aliasSlot >= 0;
          if (p.use == TextureUse::ColorAttachment) {
            transitionTexture(cmd, *b.texture, colorAttachmentWrite(), discard);
          } else if (p.use == TextureUse::DepthAttachment) {
            transitionTexture(cmd, *b.texture, depthAttachmentWrite(), discard);
          } else if (discard) {
            transitionTexture(cmd, *b.texture, storageWrite(), true);
          }
        }
      }
      ctx.bindings_.push_back(b);
    }
    if (queries) {
      vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, queries,
                           uint32_t(2 * position));
    }
    n.pass->execute(ctx);
    if (queries) {
      vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, queries,
                           uint32_t(2 * position + 1));
    }
  }
  // Leave marked outputs readable by transfers and later frames' shaders alike.
  for (Resource& r : g.resources) {
    if (r.marked && r.importIndex < 0 && r.desc.kind == ResourceKind::Texture) {
      transitionTexture(cmd, g.current(r, frame), storageRead());
    }
  }
  // Host resources: keep a copy for history readers, then hand them back as the host asked.
  for (ImportState& state : g.importStates) {
    if (state.resource < 0) continue;
    Resource& r = g.resources[size_t(state.resource)];
    if (r.desc.kind == ResourceKind::Buffer) {
      exitBarrier(cmd, nullptr, &r.buffers[0], state.buffer.exit);
      continue;
    }
    Texture& host = r.textures[0].texture;
    if (r.history) {
      Texture& copy = r.textures[1].texture;
      transitionTexture(cmd, host, transferSource());
      transitionTexture(cmd, copy, transferDestination());
      VkImageCopy region{};
      region.srcSubresource = {host.aspect(), 0, 0, host.layers};
      region.dstSubresource = region.srcSubresource;
      region.extent = {host.width, host.height, 1};
      vkCmdCopyImage(cmd, host.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, copy.image,
                     VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    }
    exitBarrier(cmd, &host, nullptr, state.texture.exit);
  }
}

void Graph::execute() {
  Impl& g = *impl_;
  VkDevice dev = g.device.handle();
  vkResetCommandBuffer(g.cmd, 0);
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkCheck(vkBeginCommandBuffer(g.cmd, &begin), "vkBeginCommandBuffer");
  try {
    g.recordFrame(g.cmd, frame_);
  } catch (...) {
    vkEndCommandBuffer(g.cmd);
    throw;
  }
  vkCheck(vkEndCommandBuffer(g.cmd), "vkEndCommandBuffer");
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &g.cmd;
  vkCheck(vkResetFences(dev, 1, &g.fence), "vkResetFences");
  vkCheck(vkQueueSubmit(g.device.queue(), 1, &submit, g.fence), "vkQueueSubmit");
  vkCheck(vkWaitForFences(dev, 1, &g.fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  readTimings(true);
  g.historyValid = true;
  g.previousCamera = g.camera;
  g.hasPreviousCamera = true;
  ++frame_;
}

void Graph::readTimings(bool wait) {
  Impl& g = *impl_;
  if (g.queryPools.empty()) {
    timings_.clear();
    frameMs_ = 0.0;
    return;
  }
  size_t slot = g.lastQuerySlot;
  if (!g.queryPending[slot]) return;
  std::vector<uint64_t> stamps(g.order.size() * 2);
  VkResult result =
      vkGetQueryPoolResults(g.device.handle(), g.queryPools[slot], 0, uint32_t(stamps.size()),
                            stamps.size() * sizeof(uint64_t), stamps.data(), sizeof(uint64_t),
                            VK_QUERY_RESULT_64_BIT | (wait ? VK_QUERY_RESULT_WAIT_BIT : 0));
  if (result == VK_NOT_READY) return;  // keep the last timings
  vkCheck(result, "vkGetQueryPoolResults");
  g.queryPending[slot] = false;
  timings_.clear();
  double toMs = g.device.timestampPeriodNs() * 1e-6;
  for (size_t i = 0; i < g.order.size(); ++i) {
    timings_.push_back(
        {g.nodes[g.order[i]].desc.name, double(stamps[2 * i + 1] - stamps[2 * i]) * toMs});
  }
  frameMs_ = double(stamps.back() - stamps.front()) * toMs;
}

void Graph::record(VkCommandBuffer cmd, FrameStart start) {
  Impl& g = *impl_;
  // The frame that last used this frame's query pool has completed (framesInFlight contract).
  if (!g.queryPools.empty()) {
    g.lastQuerySlot = size_t(g.recorded % g.queryPools.size());
    readTimings(false);
  }
  g.recordFrame(cmd, frame_, start);
  g.historyValid = true;
  g.previousCamera = g.camera;
  g.hasPreviousCamera = true;
  ++frame_;
}

namespace {

// The import a bind call names, or an error listing the graph's imports.
const GraphDesc::Import* findImportOrThrow(const GraphDesc& desc, const std::string& name,
                                           const std::string& where) {
  const GraphDesc::Import* import = desc.findImport(name);
  if (import) return import;
  std::string known;
  for (const auto& d : desc.imports) known += (known.empty() ? "" : ", ") + d.name;
  throw Error(where + "no such import (" +
              (known.empty() ? "the graph declares none" : "imports are: " + known) + ")");
}

}  // namespace

void Graph::bindImport(const std::string& name, const ExternalTexture& texture) {
  Impl& g = *impl_;
  std::string where = g.file + ": import '" + name + "': ";
  const GraphDesc::Import* import = findImportOrThrow(desc_, name, where);
  if (import->kind != ResourceKind::Texture)
    throw Error(where + "is a buffer import; bind an ExternalBuffer");
  if (!texture.image || !texture.view) throw Error(where + "image and view must be set");
  if (texture.format != import->format) {
    throw Error(where + "declared " + std::string(formatName(import->format)) +
                " but the bound image is " + std::string(formatName(texture.format)));
  }
  uint32_t w = std::max(1u, uint32_t(std::lround(g.options.width * import->scale)));
  uint32_t h = std::max(1u, uint32_t(std::lround(g.options.height * import->scale)));
  if (texture.width != w || texture.height != h) {
    throw Error(where + "expected " + std::to_string(w) + "x" + std::to_string(h) +
                " (the graph's frame size" +
                (import->scale != 1.0f ? " times " + std::to_string(import->scale) : "") +
                ") but the bound image is " + std::to_string(texture.width) + "x" +
                std::to_string(texture.height));
  }
  auto& state = g.importStates[size_t(import - desc_.imports.data())];
  VkImageUsageFlags missing = state.requiredUsage & ~texture.usage;
  if (texture.usage != 0 && missing) {
    std::string names;
    auto add = [&](VkImageUsageFlags bit, const char* n) {
      if (missing & bit) names += (names.empty() ? "" : ", ") + std::string(n);
    };
    add(VK_IMAGE_USAGE_STORAGE_BIT, "STORAGE");
    add(VK_IMAGE_USAGE_SAMPLED_BIT, "SAMPLED");
    add(VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT, "COLOR_ATTACHMENT");
    add(VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, "DEPTH_STENCIL_ATTACHMENT");
    add(VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "TRANSFER_SRC (a history edge reads it)");
    throw Error(where + "the image lacks the usage its ports need: " + names);
  }
  state.texture = texture;
  state.bound = true;
}

void Graph::bindImport(const std::string& name, const ExternalBuffer& buffer) {
  Impl& g = *impl_;
  std::string where = g.file + ": import '" + name + "': ";
  const GraphDesc::Import* import = findImportOrThrow(desc_, name, where);
  if (import->kind != ResourceKind::Buffer)
    throw Error(where + "is a texture import; bind an ExternalTexture");
  if (!buffer.buffer) throw Error(where + "buffer must be set");
  auto& state = g.importStates[size_t(import - desc_.imports.data())];
  if (buffer.size < state.requiredBytes) {
    throw Error(where + "the ports need " + std::to_string(state.requiredBytes) +
                " bytes but the bound buffer has " + std::to_string(buffer.size));
  }
  state.buffer = buffer;
  state.bound = true;
}

uint32_t Graph::width() const {
  return impl_->options.width;
}

uint32_t Graph::height() const {
  return impl_->options.height;
}

const Camera& Graph::camera() const {
  return impl_->camera;
}

void Graph::resize(uint32_t width, uint32_t height) {
  if (width == 0 || height == 0) throw Error("graph size must be at least 1x1");
  GraphOptions options = impl_->options;
  options.width = width;
  options.height = height;
  Camera camera = impl_->camera;
  auto old = std::move(impl_);
  vkDeviceWaitIdle(old->device.handle());
  impl_ = std::make_unique<Impl>(old->device, old->registry, old->shaders, options);
  try {
    build();
  } catch (...) {
    impl_ = std::move(old);
    throw;
  }
  impl_->camera = camera;
  frame_ = 0;
  timings_.clear();
  frameMs_ = 0.0;
}

bool Graph::setParam(const std::string& passName, const std::string& param, const Json& value) {
  auto it = std::find_if(desc_.passes.begin(), desc_.passes.end(),
                         [&](const GraphDesc::Pass& p) { return p.name == passName; });
  if (it == desc_.passes.end()) throw Error("graph has no pass '" + passName + "'");
  const PassInfo* info = impl_->registry.find(it->type);
  const ParamDesc* declared = info ? info->schema.find(param) : nullptr;
  std::string where = impl_->file + ": " + it->path + ".params." + param + ": ";
  if (!declared) {
    std::string known;
    if (info) {
      for (const ParamDesc& d : info->schema.params())
        known += (known.empty() ? "" : ", ") + d.name;
    }
    throw Error(where + "unknown parameter (expected one of: " + known + ")");
  }
  std::string problem = info->schema.check(param, value);
  if (!problem.empty()) throw Error(where + problem);
  Json stored = value;
  if (declared->type == ParamType::Int) stored = int(value.get<double>());
  Json previous = it->params.contains(param) ? it->params[param] : Json();
  it->params[param] = stored;
  if (!declared->recompiles) {
    pass(passName).params().set(param, stored);
    return false;
  }
  try {
    Camera camera = impl_->camera;
    resize(impl_->options.width, impl_->options.height);
    impl_->camera = camera;
  } catch (...) {
    if (previous.is_null()) {
      it->params.erase(param);
    } else {
      it->params[param] = previous;
    }
    throw;
  }
  return true;
}

std::vector<std::string> Graph::executionOrder() const {
  std::vector<std::string> names;
  for (size_t i : impl_->order) names.push_back(impl_->nodes[i].desc.name);
  return names;
}

std::vector<std::string> Graph::culledPasses() const {
  std::vector<std::string> names;
  for (const Node& n : impl_->nodes) {
    if (!n.alive) names.push_back(n.desc.name);
  }
  return names;
}

MemoryReport Graph::memory() const {
  return impl_->memory;
}

std::vector<std::string> Graph::outputs() const {
  std::vector<std::string> keys;
  for (const auto& o : desc_.outputs) keys.push_back(o.pass + "." + o.port);
  return keys;
}

Texture& Graph::texture(const std::string& passDotPort) {
  auto it = impl_->resourceByKey.find(passDotPort);
  if (it == impl_->resourceByKey.end() ||
      impl_->resources[it->second].desc.kind != ResourceKind::Texture) {
    throw Error("graph has no texture '" + passDotPort + "'");
  }
  Resource& r = impl_->resources[it->second];
  // The value written by the last executed frame.
  return impl_->current(r, frame_ == 0 ? 0 : frame_ - 1);
}

bool Graph::isBuffer(const std::string& passDotPort) const {
  auto it = impl_->resourceByKey.find(passDotPort);
  return it != impl_->resourceByKey.end() &&
         impl_->resources[it->second].desc.kind == ResourceKind::Buffer;
}

Buffer& Graph::buffer(const std::string& passDotPort) {
  auto it = impl_->resourceByKey.find(passDotPort);
  if (it == impl_->resourceByKey.end() ||
      impl_->resources[it->second].desc.kind != ResourceKind::Buffer) {
    throw Error("graph has no buffer '" + passDotPort + "'");
  }
  // The one the last frame wrote.
  Impl& g = *impl_;
  return g.currentBuffer(g.resources[it->second], frame_ == 0 ? 0 : frame_ - 1);
}

RenderPass& Graph::pass(const std::string& name) {
  for (Node& n : impl_->nodes) {
    if (n.desc.name == name) return *n.pass;
  }
  throw Error("graph has no pass '" + name + "'");
}

std::string Graph::dot() const {
  std::ostringstream out;
  out << "digraph \"" << (desc_.name.empty() ? "graph" : desc_.name) << "\" {\n"
      << "  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n";
  for (const Node& n : impl_->nodes) {
    out << "  \"" << n.desc.name << "\" [label=\"" << n.desc.name << "\\n(" << n.desc.type << ")\"";
    if (!n.alive) out << ", color=gray, fontcolor=gray";
    out << "];\n";
  }
  for (const auto& e : desc_.edges) {
    out << "  \"" << e.fromPass << "\" -> \"" << e.toPass << "\" [label=\"" << e.fromPort << " → "
        << e.toPort << "\"];\n";
  }
  for (const auto& e : desc_.history) {
    out << "  \"" << e.fromPass << "\" -> \"" << e.toPass << "\" [label=\"" << e.fromPort << " → "
        << e.toPort << " (previous frame)\", style=dashed];\n";
  }
  for (const auto& o : desc_.outputs) {
    std::string id = "out:" + o.pass + "." + o.port;
    out << "  \"" << id << "\" [label=\"" << o.pass << "." << o.port << "\", shape=note];\n"
        << "  \"" << o.pass << "\" -> \"" << id << "\";\n";
  }
  out << "}\n";
  return out.str();
}

}  // namespace guidegraph
