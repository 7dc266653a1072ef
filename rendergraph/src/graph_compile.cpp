// Graph compilation, second phase: resources with lifetimes, transient textures aliased by
// greedy interval colouring, history double-buffers, imports, and the passes' pipelines.
#include <algorithm>
#include <set>

#include "graph_impl.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene_resources.h"

namespace guidegraph {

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
    info.queryCount = uint32_t(order.size() * 2) + kMaxStageMarks;
    queryPools.resize(device.framesInFlight());
    queryPending.assign(queryPools.size(), false);
    stageMarks.assign(queryPools.size(), {});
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
  if (options.scene) camera = options.scene->camera();

  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = device.commandPool();
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  vkCheck(vkAllocateCommandBuffers(device.handle(), &alloc, &cmd), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fenceInfo{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vkCheck(vkCreateFence(device.handle(), &fenceInfo, nullptr, &fence), "vkCreateFence");
}

}  // namespace guidegraph
