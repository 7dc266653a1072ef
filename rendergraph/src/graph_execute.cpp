// Executing a compiled graph: per frame, the frame data, each pass between automatic
// barriers, history copies, exit states for imports, and timestamp readback.
#include <cmath>
#include <cstdio>

#include "graph_impl.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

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
    vkCmdResetQueryPool(cmd, queries, 0, uint32_t(g.order.size() * 2) + kMaxStageMarks);
    g.queryPending[g.lastQuerySlot] = true;
    g.stageMarks[g.lastQuerySlot].clear();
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
      std::vector<StageMark>* marks = &g.stageMarks[g.lastQuerySlot];
      ctx.markStage_ = [&g, marks, cmd, queries, position](const char* name) {
        if (marks->size() >= kMaxStageMarks) {
          if (!g.stageMarksDropped) {
            std::fprintf(stderr,
                         "guidegraph: warning: %s: more than %u stage marks in one frame; "
                         "pass '%s' and later ones lose their stage '%s' and beyond\n",
                         g.file.c_str(), kMaxStageMarks,
                         g.nodes[g.order[position]].desc.name.c_str(), name);
          }
          g.stageMarksDropped = true;
          return;
        }
        vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, queries,
                             uint32_t(2 * g.order.size() + marks->size()));
        marks->push_back({position, name});
      };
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
  const std::vector<Impl::StageMark>& marks = g.stageMarks[slot];
  std::vector<uint64_t> stamps(g.order.size() * 2 + marks.size());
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
        {g.nodes[g.order[i]].desc.name, double(stamps[2 * i + 1] - stamps[2 * i]) * toMs, {}});
  }
  // Each stage runs from the previous mark of its pass, or from the pass's start.
  std::vector<uint64_t> stageStart(g.order.size());
  for (size_t i = 0; i < g.order.size(); ++i) stageStart[i] = stamps[2 * i];
  for (size_t m = 0; m < marks.size(); ++m) {
    uint64_t stamp = stamps[2 * g.order.size() + m];
    size_t p = marks[m].position;
    timings_[p].stages.push_back({marks[m].name, double(stamp - stageStart[p]) * toMs});
    stageStart[p] = stamp;
  }
  frameMs_ = double(stamps[2 * g.order.size() - 1] - stamps.front()) * toMs;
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

}  // namespace guidegraph
