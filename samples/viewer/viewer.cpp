// The viewer's frame loop (viewer.h): it builds the viewer from its parts, loads graphs, turns
// this frame's input into camera motion, records the graphs and the blit into the swapchain
// image, and presents. The window and swapchain are in viewer_window.cpp, the camera
// controller in viewer_camera.cpp and the captures in viewer_capture.cpp.
#include "viewer.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "common/all_passes.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"
#include "viewer_window.h"

namespace guidegraph::viewer {

Viewer::Viewer(const ViewerOptions& options) : options_(options), vk_(std::make_unique<Vulkan>()) {
  ui_ = options.ui;
  renderScale_ = std::clamp(options.renderScale, kMinRenderScale, 1.0f);
  createWindow();
  createVulkan();

  DeviceOptions deviceOptions;
  deviceOptions.validation = options.validation;
  deviceOptions.framesInFlight = kFramesInFlight;
  device_ =
      std::make_unique<Device>(ExternalDevice{vk_->instance, vk_->physical, vk_->device, vk_->queue,
                                              vk_->family, vk_->features->chain()},
                               deviceOptions);
  registry_ = std::make_unique<PassRegistry>();
  registerAllPasses(*registry_);
  registry_->loadDefaultPlugins();  // passes beyond the linked ones
  shaders_ = ShaderLibrary::createDefault();
  scene_ = std::make_shared<Scene>(loadScene(options.scene));
  gpuScene_ = std::make_unique<GpuScene>(*device_, scene_);
  // The defaults the loader chose (camera, white environment) and what it skipped.
  for (const std::string& warning : scene_->warnings)
    std::fprintf(stderr, "guidegraph-view: warning: %s: %s\n", options.scene.string().c_str(),
                 warning.c_str());
  setCamera(scene_->camera);
  float radius = glm::length(scene_->bounds.diagonal()) * 0.5f;
  controller_.speed = std::max(0.1f, radius * 0.5f);

  int fbw = 0, fbh = 0;
  glfwGetFramebufferSize(window_, &fbw, &fbh);
  width_ = uint32_t(std::max(1, fbw));
  height_ = uint32_t(std::max(1, fbh));
  createSwapchain();
  createUi();

  std::filesystem::path dir = options.graph.parent_path();
  graphs_.push_back(options.graph);
  for (const char* name : {"pt", "pg", "pt_svgf", "pg_svgf", "pg_world", "pg_debug"}) {
    std::filesystem::path candidate = dir / (std::string(name) + ".json");
    std::error_code ec;
    if (std::filesystem::exists(candidate) &&
        !std::filesystem::equivalent(candidate, options.graph, ec))
      graphs_.push_back(candidate);
  }
  loadGraph(options.graph);
  if (!options.splitGraph.empty()) setSplit(options.splitGraph);
  last_ = std::chrono::steady_clock::now();
}

Viewer::~Viewer() {
  // Only what must happen while every member is still alive: the GPU stops and ImGui's
  // backends let go of the window and the device. The members are then destroyed in reverse
  // declaration order (viewer.h): graphs and the GPU scene, guidegraph's Device, and last vk_
  // with the VkDevice, surface, instance and window. A graph released after the VkDevice would
  // wait on a destroyed device (the split view's graph once did, aborting at exit).
  waitIdle();
  if (ImGui::GetCurrentContext()) {
    ImGui_ImplVulkan_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
}

std::unique_ptr<Graph> Viewer::makeGraph(const std::filesystem::path& file) {
  GraphDesc desc = GraphDesc::load(file);
  GraphOptions options;
  options.width = renderWidth();
  options.height = renderHeight();
  options.scene = gpuScene_.get();
  waitIdle();
  return std::make_unique<Graph>(*device_, *registry_, *shaders_, desc, options);
}

uint32_t Viewer::renderWidth() const {
  return std::max(1u, uint32_t(std::lround(double(width_) * renderScale_)));
}

uint32_t Viewer::renderHeight() const {
  return std::max(1u, uint32_t(std::lround(double(height_) * renderScale_)));
}

void Viewer::loadGraph(const std::filesystem::path& file) {
  graph_ = makeGraph(file);
  inspection_.reset();
  if (inspecting_) {
    try {
      inspectPixel(inspectX_, inspectY_);
    } catch (const Error&) {
      stopInspecting();  // the new graph has no GuideDebug pass, or is smaller
    }
  }
  graphFile_ = file;
  timingHistory_.clear();
  std::vector<std::string> shown = displayableOutputs();
  if (shown.empty()) throw Error(file.string() + ": the graph marks no displayable texture");
  if (std::find(shown.begin(), shown.end(), displayed_) == shown.end()) displayed_ = shown[0];
  status_ = "loaded " + file.filename().string();
}

std::vector<std::string> displayableOutputsOf(Graph& graph) {
  std::vector<std::string> out;
  for (const std::string& o : graph.outputs()) {
    if (graph.isBuffer(o)) continue;
    const Texture& t = graph.texture(o);
    if (isFloatFormat(t.format) && !isDepthFormat(t.format)) out.push_back(o);
  }
  return out;
}

std::vector<std::string> Viewer::displayableOutputs() {
  return displayableOutputsOf(*graph_);
}

void Viewer::selectOutput(const std::string& passDotPort) {
  std::vector<std::string> shown = displayableOutputs();
  if (std::find(shown.begin(), shown.end(), passDotPort) == shown.end()) {
    std::string list;
    for (const auto& s : shown) list += (list.empty() ? "" : ", ") + s;
    throw Error("cannot display '" + passDotPort + "' (displayable outputs: " + list + ")");
  }
  displayed_ = passDotPort;
}

void Viewer::setParam(const std::string& pass, const std::string& param, const Json& value) {
  waitIdle();  // a recompiling parameter rebuilds the graph
  graph_->setParam(pass, param, value);
  graph_->reset();
  status_ = pass + "." + param + " = " + value.dump();
}

void Viewer::resetAccumulation() {
  graph_->reset();
  if (split_) split_->reset();
  status_ = "reset";
}

void Viewer::switchGraph(const std::filesystem::path& graph) {
  std::string keep = displayed_;
  loadGraph(graph);
  std::vector<std::string> shown = displayableOutputs();
  if (std::find(shown.begin(), shown.end(), keep) != shown.end()) displayed_ = keep;
}

void Viewer::setCamera(const Camera& camera) {
  camera_ = camera;
  controller_.aimFrom(camera);
}

void Viewer::setCameraMode(CameraMode mode) {
  controller_.mode = mode;
  if (mode == CameraMode::Orbit) setCamera(camera_);  // orbit about the current target
  if (mode == CameraMode::Path) pathTime_ = 0.0f;
}

void Viewer::updateCamera(float seconds) {
  if (controller_.mode == CameraMode::Path) {
    const CameraPath& path = scene_->cameraPath;
    if (path.empty()) return;
    pathTime_ += seconds;
    float duration = std::max(path.duration(), 1e-3f);
    camera_ = scene_->cameraAt(path.keyframes.front().time + std::fmod(pathTime_, duration));
    return;
  }
  // What the panel, the divider and the inspector leave of the mouse and keyboard.
  ImGuiIO& io = ImGui::GetIO();
  CameraInput input;
  glfwGetCursorPos(window_, &input.cursorX, &input.cursorY);
  int button =
      controller_.mode == CameraMode::Fly ? GLFW_MOUSE_BUTTON_RIGHT : GLFW_MOUSE_BUTTON_LEFT;
  input.rotateHeld = glfwGetMouseButton(window_, button) == GLFW_PRESS && !io.WantCaptureMouse &&
                     !draggingDivider_ && !io.KeyCtrl;
  if (!io.WantCaptureKeyboard) {
    auto key = [&](int k) { return glfwGetKey(window_, k) == GLFW_PRESS ? 1.0f : 0.0f; };
    input.forward = key(GLFW_KEY_W) - key(GLFW_KEY_S);
    input.right = key(GLFW_KEY_D) - key(GLFW_KEY_A);
    input.up = key(GLFW_KEY_E) - key(GLFW_KEY_Q);
    input.fast = key(GLFW_KEY_LEFT_SHIFT) > 0.0f;
  }
  controller_.update(camera_, input, seconds);
}

void Viewer::record(uint32_t imageIndex, bool capture) {
  Vulkan& v = *vk_;
  VkCommandBuffer cmd = v.cmds[v.frame % kFramesInFlight];
  vkResetCommandBuffer(cmd, 0);
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");

  graph_->setCamera(camera_);
  graph_->record(cmd);
  if (split_) {
    split_->setCamera(camera_);
    split_->record(cmd, FrameStart::SameFrame);
  }

  // The displayed output, scaled into the swapchain image (nearest: a reduced render scale
  // shows its pixels as they are). In split view the main graph fills the left of the
  // divider and the split graph the right, each its own part of the same image.
  VkImage target = v.images[imageIndex];
  barrier(cmd, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
          VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, 0, VK_PIPELINE_STAGE_2_BLIT_BIT,
          VK_ACCESS_2_TRANSFER_WRITE_BIT);
  auto blitColumns = [&](Texture& shown, float from, float to) {
    int32_t srcX0 = int32_t(std::lround(from * float(shown.width)));
    int32_t srcX1 = int32_t(std::lround(to * float(shown.width)));
    int32_t dstX0 = int32_t(std::lround(from * float(v.extent.width)));
    int32_t dstX1 = int32_t(std::lround(to * float(v.extent.width)));
    if (srcX1 <= srcX0 || dstX1 <= dstX0) return;
    transitionTexture(cmd, shown, transferSource());
    VkImageBlit blit{};
    blit.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    blit.srcOffsets[0] = {srcX0, 0, 0};
    blit.srcOffsets[1] = {srcX1, int32_t(shown.height), 1};
    blit.dstSubresource = blit.srcSubresource;
    blit.dstOffsets[0] = {dstX0, 0, 0};
    blit.dstOffsets[1] = {dstX1, int32_t(v.extent.height), 1};
    vkCmdBlitImage(cmd, shown.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target,
                   VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &blit, VK_FILTER_NEAREST);
  };
  float divider = split_ ? splitPosition_ : 1.0f;
  blitColumns(graph_->texture(displayed_), 0.0f, divider);
  if (split_) blitColumns(split_->texture(splitDisplayed_), divider, 1.0f);
  if (capture) {
    recordCaptureCopy(imageIndex);
  } else {
    barrier(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
            VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_BLIT_BIT,
            VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
            VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  }

  VkRenderPassBeginInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  rp.renderPass = v.renderPass;
  rp.framebuffer = v.framebuffers[imageIndex];
  rp.renderArea = {{0, 0}, v.extent};
  vkCmdBeginRenderPass(cmd, &rp, VK_SUBPASS_CONTENTS_INLINE);
  if (ui_ && !capture) ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), cmd);
  vkCmdEndRenderPass(cmd);
  check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
}

bool Viewer::frame() {
  Vulkan& v = *vk_;
  glfwPollEvents();
  if (glfwWindowShouldClose(window_)) return false;
  auto now = std::chrono::steady_clock::now();
  float seconds = std::min(0.25f, std::chrono::duration<float>(now - last_).count());

  if (resizePending_) {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    if (w == 0 || h == 0) {  // minimised
      glfwWaitEventsTimeout(0.1);
      return true;
    }
    resize(uint32_t(w), uint32_t(h));
  }

  ImGui_ImplVulkan_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  pointerInput();
  updateCamera(seconds);
  if (!ImGui::GetIO().WantCaptureKeyboard) {
    if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape)))
      glfwSetWindowShouldClose(window_, GLFW_TRUE);
    if (ImGui::IsKeyPressed(GLFW_KEY_F5)) v.pending.push_back([this] { resetAccumulation(); });
    if (ImGui::IsKeyPressed(GLFW_KEY_TAB)) ui_ = !ui_;
    if (ImGui::IsKeyPressed(GLFW_KEY_F2)) {
      v.pending.push_back([this] { screenshot("screenshot-" + std::to_string(presented_)); });
    }
  }
  if (ui_) drawUi();
  ImGui::Render();
  // UI actions run between frames, never while the panel still refers to the old graph.
  for (auto& action : v.pending) {
    try {
      action();
    } catch (const Error& e) {
      status_ = e.what();
      std::fprintf(stderr, "guidegraph-view: %s\n", e.what());
    }
  }
  v.pending.clear();

  uint32_t slot = uint32_t(v.frame % kFramesInFlight);
  check(vkWaitForFences(v.device, 1, &v.fences[slot], VK_TRUE, UINT64_MAX), "vkWaitForFences");
  uint32_t imageIndex = 0;
  VkResult acquired = vkAcquireNextImageKHR(v.device, v.swapchain, UINT64_MAX, v.acquired[slot],
                                            VK_NULL_HANDLE, &imageIndex);
  if (acquired == VK_ERROR_OUT_OF_DATE_KHR) {
    resizePending_ = true;
    return true;
  }
  if (acquired != VK_SUBOPTIMAL_KHR) check(acquired, "vkAcquireNextImageKHR");
  check(vkResetFences(v.device, 1, &v.fences[slot]), "vkResetFences");
  bool capture = v.captureNext;
  record(imageIndex, capture);
  VkPipelineStageFlags waitStage =
      VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.waitSemaphoreCount = 1;
  submit.pWaitSemaphores = &v.acquired[slot];
  submit.pWaitDstStageMask = &waitStage;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &v.cmds[slot];
  submit.signalSemaphoreCount = 1;
  submit.pSignalSemaphores = &v.renderDone[imageIndex];
  check(vkQueueSubmit(v.queue, 1, &submit, v.fences[slot]), "vkQueueSubmit");
  VkPresentInfoKHR present{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
  present.waitSemaphoreCount = 1;
  present.pWaitSemaphores = &v.renderDone[imageIndex];
  present.swapchainCount = 1;
  present.pSwapchains = &v.swapchain;
  present.pImageIndices = &imageIndex;
  VkResult presented = vkQueuePresentKHR(v.queue, &present);
  if (presented == VK_ERROR_OUT_OF_DATE_KHR || presented == VK_SUBOPTIMAL_KHR) {
    resizePending_ = true;
  } else {
    check(presented, "vkQueuePresentKHR");
  }
  ++v.frame;
  ++presented_;
  if (capture) v.captureNext = false;
  if (inspecting_) readInspection();

  // Honest frame time: wall clock from one presented frame to the next, waits included.
  auto end = std::chrono::steady_clock::now();
  cpuFrameMs_ = std::chrono::duration<double, std::milli>(end - last_).count();
  averageFrameMs_ = presented_ == 1 ? cpuFrameMs_ : 0.95 * averageFrameMs_ + 0.05 * cpuFrameMs_;
  last_ = end;
  if (!graph_->lastTimings().empty()) {
    timingHistory_.push_back(graph_->lastTimings());
    if (timingHistory_.size() > 120) timingHistory_.pop_front();
  }
  return true;
}

void Viewer::defer(std::function<void()> action) {
  vk_->pending.push_back(std::move(action));
}

void Viewer::run() {
  while (frame()) {
  }
  waitIdle();
}

}  // namespace guidegraph::viewer
