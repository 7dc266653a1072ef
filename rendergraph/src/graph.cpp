// Compiling a GraphDesc (validation, culling, order, lifetimes, aliasing, history) and
// executing it per frame.
#include "guidegraph/graph.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "graph_impl.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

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

void Graph::setCamera(const Camera& camera) {
  impl_->camera = camera;
}

void Graph::setSeed(uint32_t seed) {
  impl_->options.seed = seed;
}

uint32_t Graph::seed() const {
  return impl_->options.seed;
}

void Graph::reset() {
  impl_->historyValid = false;
  impl_->hasPreviousCamera = false;
  frame_ = 0;
  for (Node& n : impl_->nodes) n.pass->reset();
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
  if (!info) throw Error("pass '" + passName + "' has an unregistered type '" + it->type + "'");
  Json stored = info->schema.accept(param, value, impl_->file + ": " + it->path + ".params");
  const ParamDesc* declared = info->schema.find(param);
  // The host's relative path is relative to its working directory, not to the graph file:
  // stored absolute so a rebuild (resize, a recompiling parameter) reads the same file.
  if (declared->type == ParamType::Path && !value.get_ref<const std::string&>().empty())
    stored = std::filesystem::absolute(value.get<std::string>()).lexically_normal().string();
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
  // Its memory is another texture's once its last reader has run, so what the host would read
  // or write there would be gone.
  if (r.transient) {
    throw Error("graph texture '" + passDotPort +
                "' is transient (its memory is shared with other textures within a frame): list "
                "it in the graph's \"outputs\" to read or write it");
  }
  // The value written by the last executed frame.
  return impl_->current(r, frame_ == 0 ? 0 : frame_ - 1);
}

bool Graph::isBuffer(const std::string& passDotPort) const {
  auto it = impl_->resourceByKey.find(passDotPort);
  return it != impl_->resourceByKey.end() &&
         impl_->resources[it->second].desc.kind == ResourceKind::Buffer;
}

bool Graph::hasTexture(const std::string& passDotPort) const {
  auto it = impl_->resourceByKey.find(passDotPort);
  return it != impl_->resourceByKey.end() &&
         impl_->resources[it->second].desc.kind == ResourceKind::Texture;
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
