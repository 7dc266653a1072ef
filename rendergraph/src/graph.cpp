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
  Buffer buffer;
  VkDeviceMemory bufferMemory = VK_NULL_HANDLE;
  uint32_t width = 0, height = 0;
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
  VkQueryPool queries = VK_NULL_HANDLE;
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
  Texture& current(Resource& r, uint64_t frame) {
    return r.textures[r.history ? frame % 2 : 0].texture;
  }
  Texture& previous(Resource& r, uint64_t frame) { return r.textures[(frame + 1) % 2].texture; }
};

Graph::Impl::~Impl() {
  VkDevice dev = device.handle();
  vkDeviceWaitIdle(dev);
  nodes.clear();  // passes own pipelines that reference nothing below, but go first anyway
  for (Resource& r : resources) {
    for (PhysicalTexture& t : r.textures) {
      if (t.texture.view) vkDestroyImageView(dev, t.texture.view, nullptr);
      if (t.texture.image) vkDestroyImage(dev, t.texture.image, nullptr);
      if (t.ownMemory) vkFreeMemory(dev, t.ownMemory, nullptr);
    }
    if (r.buffer.buffer) vkDestroyBuffer(dev, r.buffer.buffer, nullptr);
    if (r.bufferMemory) vkFreeMemory(dev, r.bufferMemory, nullptr);
  }
  for (Slot& s : slots) {
    if (s.memory) vkFreeMemory(dev, s.memory, nullptr);
  }
  if (frameData.buffer) vkDestroyBuffer(dev, frameData.buffer, nullptr);
  if (frameDataMemory) vkFreeMemory(dev, frameDataMemory, nullptr);
  if (queries) vkDestroyQueryPool(dev, queries, nullptr);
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

void Graph::Impl::validateEdges(const GraphDesc& desc) {
  std::map<std::string, std::string> fedBy;  // "pass.input" -> path of the edge feeding it
  auto check = [&](const GraphDesc::Edge& e, bool history) {
    Node& from = node(e.fromPass, e.path + "[0]");
    Node& to = node(e.toPass, e.path + "[1]");
    const PortDesc& out = port(from, e.fromPort, PortDirection::Output, e.path + "[0]");
    const PortDesc& in = port(to, e.toPort, PortDirection::Input, e.path + "[1]");
    std::string a = e.fromPass + "." + e.fromPort, b = e.toPass + "." + e.toPort;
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
    if (in.kind == ResourceKind::Texture && !sameSize(out, in)) {
      fail(e.path, "size mismatch: '" + a + "' is " + sizeText(out) + " but '" + b + "' expects " +
                       sizeText(in));
    }
    if (in.kind == ResourceKind::Buffer && (in.bytesPerPixel || in.fixedBytes) &&
        (in.bytesPerPixel != out.bytesPerPixel || in.fixedBytes != out.fixedBytes)) {
      fail(e.path, "size mismatch: buffer '" + a + "' has " + std::to_string(out.bytesPerPixel) +
                       " bytes per pixel + " + std::to_string(out.fixedBytes) + " but '" + b +
                       "' expects " + std::to_string(in.bytesPerPixel) + " + " +
                       std::to_string(in.fixedBytes));
    }
    if (history && out.kind == ResourceKind::Buffer) {
      fail(e.path, "history edges carry textures; '" + a + "' is a buffer");
    }
    auto [it, inserted] = fedBy.emplace(b, e.path);
    if (!inserted)
      fail(e.path,
           "input '" + b + "' is already fed by " + it->second + " (an input takes one edge)");
  };
  for (const auto& e : desc.edges) check(e, false);
  for (const auto& e : desc.history) check(e, true);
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
  while (!work.empty()) {
    size_t i = work.back();
    work.pop_back();
    if (nodes[i].alive) continue;
    nodes[i].alive = true;
    // A history edge makes its producer needed too: the consumer reads its last value.
    for (const auto* list : {&desc.edges, &desc.history}) {
      for (const auto& e : *list) {
        if (e.toPass != nodes[i].desc.name) continue;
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
  auto bind = [&](const GraphDesc::Edge& e, bool previousFrame) {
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
    if (r.marked) r.lastUse = int(order.size());  // read back after the frame
  }
}

void Graph::Impl::allocate() {
  VkDevice dev = device.handle();
  for (Resource& r : resources) {
    if (r.desc.kind == ResourceKind::Buffer) {
      uint64_t bytes = r.desc.bytesPerPixel * options.width * options.height + r.desc.fixedBytes;
      r.buffer.name = r.key;
      r.buffer.size = std::max<uint64_t>(bytes, 16);
      VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
      info.size = r.buffer.size;
      info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                   VK_BUFFER_USAGE_TRANSFER_DST_BIT;
      vkCheck(vkCreateBuffer(dev, &info, nullptr, &r.buffer.buffer), "vkCreateBuffer");
      VkMemoryRequirements req;
      vkGetBufferMemoryRequirements(dev, r.buffer.buffer, &req);
      r.bufferMemory = device.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
      vkBindBufferMemory(dev, r.buffer.buffer, r.bufferMemory, 0);
      memory.bytesWithoutAliasing += req.size;
      memory.bytesWithAliasing += req.size;
      continue;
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
    size_t copies = r.history ? 2 : 1;
    r.textures.resize(copies);
    for (size_t c = 0; c < copies; ++c) {
      PhysicalTexture& t = r.textures[c];
      t.texture.name = r.key + (r.history ? (c ? "#1" : "#0") : "");
      t.texture.format = r.desc.format;
      t.texture.width = r.width;
      t.texture.height = r.height;
      t.texture.usage = usage;
      VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
      info.imageType = VK_IMAGE_TYPE_2D;
      info.format = vkFormat;
      info.extent = {r.width, r.height, 1};
      info.mipLevels = 1;
      info.arrayLayers = 1;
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
    slot.memory = device.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    memory.bytesWithAliasing += slot.size;
  }
  memory.transientTextures = uint32_t(transients.size());
  memory.aliasSlots = uint32_t(slots.size());

  for (Resource& r : resources) {
    for (PhysicalTexture& t : r.textures) {
      if (r.aliasSlot >= 0) {
        vkCheck(vkBindImageMemory(dev, t.texture.image, slots[size_t(r.aliasSlot)].memory, 0),
                "vkBindImageMemory (aliased)");
      } else {
        t.ownMemory = device.allocate(t.requirements, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        vkCheck(vkBindImageMemory(dev, t.texture.image, t.ownMemory, 0), "vkBindImageMemory");
        memory.bytesWithAliasing += t.requirements.size;
      }
      VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
      view.image = t.texture.image;
      view.viewType = VK_IMAGE_VIEW_TYPE_2D;
      view.format = toVkFormat(t.texture.format);
      view.subresourceRange = {t.texture.aspect(), 0, 1, 0, 1};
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
    vkCheck(vkCreateQueryPool(device.handle(), &info, nullptr, &queries), "vkCreateQueryPool");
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

void Graph::execute() {
  Impl& g = *impl_;
  VkDevice dev = g.device.handle();
  g.device.beginFrame();
  vkResetCommandBuffer(g.cmd, 0);
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkCheck(vkBeginCommandBuffer(g.cmd, &begin), "vkBeginCommandBuffer");
  if (g.queries) vkCmdResetQueryPool(g.cmd, g.queries, 0, uint32_t(g.order.size() * 2));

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
    data.frameInfo = {g.options.width, g.options.height, uint32_t(frame_), g.options.seed};
    data.depthRange = {c.zNear, 0.0f, 0.0f, 0.0f};
    transitionBuffer(g.cmd, g.frameData, transferDestination());
    vkCmdUpdateBuffer(g.cmd, g.frameData.buffer, 0, sizeof data, &data);
    transitionBuffer(g.cmd, g.frameData, shaderReadAnyStage());
  }
  if (firstFrame) {
    // History starts cleared: a pass reading it sees zeros and is told it is invalid.
    for (Resource& r : g.resources) {
      if (!r.history) continue;
      Texture& prev = g.previous(r, frame_);
      transitionTexture(g.cmd, prev, transferDestination(), true);
      VkClearColorValue zero{};
      VkImageSubresourceRange range{prev.aspect(), 0, 1, 0, 1};
      vkCmdClearColorImage(g.cmd, prev.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1,
                           &range);
    }
  }

  for (size_t position = 0; position < g.order.size(); ++position) {
    Node& n = g.nodes[g.order[position]];
    ExecuteContext ctx;
    ctx.cmd = g.cmd;
    ctx.frame = frame_;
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
        b.buffer = &r->buffer;
      } else {
        b.texture = previousFrame ? &g.previous(*r, frame_) : &g.current(*r, frame_);
        // Attachments must be in their layout before the pass begins rendering; compute
        // uses are prepared per dispatch by ComputeProgram. An aliased texture's old contents
        // belong to another resource: drop them on the producer's first touch each frame.
        if (p.direction != PortDirection::Input) {
          bool discard = r->aliasSlot >= 0;
          if (p.use == TextureUse::ColorAttachment) {
            transitionTexture(g.cmd, *b.texture, colorAttachmentWrite(), discard);
          } else if (p.use == TextureUse::DepthAttachment) {
            transitionTexture(g.cmd, *b.texture, depthAttachmentWrite(), discard);
          } else if (discard) {
            transitionTexture(g.cmd, *b.texture, storageWrite(), true);
          }
        }
      }
      ctx.bindings_.push_back(b);
    }
    if (g.queries) {
      vkCmdWriteTimestamp2(g.cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, g.queries,
                           uint32_t(2 * position));
    }
    n.pass->execute(ctx);
    if (g.queries) {
      vkCmdWriteTimestamp2(g.cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, g.queries,
                           uint32_t(2 * position + 1));
    }
  }
  // Leave marked outputs readable by transfers and later frames' shaders alike.
  for (Resource& r : g.resources) {
    if (r.marked && r.desc.kind == ResourceKind::Texture) {
      transitionTexture(g.cmd, g.current(r, frame_), storageRead());
    }
  }
  vkCheck(vkEndCommandBuffer(g.cmd), "vkEndCommandBuffer");
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &g.cmd;
  vkCheck(vkResetFences(dev, 1, &g.fence), "vkResetFences");
  vkCheck(vkQueueSubmit(g.device.queue(), 1, &submit, g.fence), "vkQueueSubmit");
  vkCheck(vkWaitForFences(dev, 1, &g.fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");

  timings_.clear();
  frameMs_ = 0.0;
  if (g.queries) {
    std::vector<uint64_t> stamps(g.order.size() * 2);
    vkCheck(vkGetQueryPoolResults(dev, g.queries, 0, uint32_t(stamps.size()),
                                  stamps.size() * sizeof(uint64_t), stamps.data(), sizeof(uint64_t),
                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
            "vkGetQueryPoolResults");
    double toMs = g.device.timestampPeriodNs() * 1e-6;
    for (size_t i = 0; i < g.order.size(); ++i) {
      timings_.push_back(
          {g.nodes[g.order[i]].desc.name, double(stamps[2 * i + 1] - stamps[2 * i]) * toMs});
    }
    frameMs_ = double(stamps.back() - stamps.front()) * toMs;
  }
  g.historyValid = true;
  g.previousCamera = g.camera;
  g.hasPreviousCamera = true;
  ++frame_;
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

Buffer& Graph::buffer(const std::string& passDotPort) {
  auto it = impl_->resourceByKey.find(passDotPort);
  if (it == impl_->resourceByKey.end() ||
      impl_->resources[it->second].desc.kind != ResourceKind::Buffer) {
    throw Error("graph has no buffer '" + passDotPort + "'");
  }
  // Buffers are never double-buffered: this is the one the last frame wrote.
  return impl_->resources[it->second].buffer;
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
