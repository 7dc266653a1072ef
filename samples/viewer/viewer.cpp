#include "viewer.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "common/all_passes.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"

namespace guidegraph::viewer {

struct Viewer::Vulkan {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t family = 0;
  std::unique_ptr<DeviceFeatures> features;
  VkSurfaceKHR surface = VK_NULL_HANDLE;
  VkSwapchainKHR swapchain = VK_NULL_HANDLE;
  VkSurfaceFormatKHR format{};
  VkPresentModeKHR presentMode = VK_PRESENT_MODE_FIFO_KHR;
  VkExtent2D extent{};
  uint32_t minImages = 2;
  std::vector<VkImage> images;
  std::vector<VkImageView> views;
  std::vector<VkFramebuffer> framebuffers;
  std::vector<VkSemaphore> renderDone;  // one per swapchain image
  VkRenderPass renderPass = VK_NULL_HANDLE;
  VkCommandPool pool = VK_NULL_HANDLE;
  VkCommandBuffer cmds[kFramesInFlight]{};
  VkFence fences[kFramesInFlight]{};
  VkSemaphore acquired[kFramesInFlight]{};
  uint64_t frame = 0;
  VkDescriptorPool imguiPool = VK_NULL_HANDLE;
  // capturePresented()
  bool captureNext = false;
  VkBuffer captureBuffer = VK_NULL_HANDLE;
  VkDeviceMemory captureMemory = VK_NULL_HANDLE;
  void* captureMapped = nullptr;
  VkExtent2D captureExtent{};
  std::vector<std::function<void()>> pending;  // UI actions, run after the panel is built
};

namespace {

void check(VkResult result, const char* what) {
  vkCheck(result, what);
}

void imguiCheck(VkResult result) {
  if (result != VK_SUCCESS)
    std::fprintf(stderr, "guidegraph-view: ImGui Vulkan error %d\n", result);
}

glm::vec3 forwardOf(float yaw, float pitch) {
  return {std::cos(pitch) * std::sin(yaw), std::sin(pitch), -std::cos(pitch) * std::cos(yaw)};
}

void barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to,
             VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
             VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess) {
  VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  b.srcStageMask = srcStage;
  b.srcAccessMask = srcAccess;
  b.dstStageMask = dstStage;
  b.dstAccessMask = dstAccess;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.imageMemoryBarrierCount = 1;
  dep.pImageMemoryBarriers = &b;
  vkCmdPipelineBarrier2(cmd, &dep);
}

}  // namespace

Viewer::Viewer(const ViewerOptions& options) : options_(options), vk_(std::make_unique<Vulkan>()) {
  ui_ = options.ui;
  renderScale_ = std::clamp(options.renderScale, kMinRenderScale, 1.0f);
  if (!glfwInit()) throw Error("guidegraph-view: cannot initialise GLFW (is DISPLAY set?)");
  if (!glfwVulkanSupported()) throw Error("guidegraph-view: GLFW finds no Vulkan loader");
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  window_ =
      glfwCreateWindow(int(options.width), int(options.height), "guidegraph", nullptr, nullptr);
  if (!window_) throw Error("guidegraph-view: cannot open a window");
  glfwSetWindowUserPointer(window_, this);
  glfwSetFramebufferSizeCallback(window_, [](GLFWwindow* w, int, int) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(w))->resizePending_ = true;
  });
  glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) {
    auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
    if (self->mode_ == CameraMode::Orbit) {
      self->orbitDistance_ = std::max(0.05f, self->orbitDistance_ * std::pow(0.9f, float(dy)));
      self->zoomed_ = true;
    } else {
      self->speed_ = std::clamp(self->speed_ * std::pow(1.2f, float(dy)), 0.01f, 1000.0f);
    }
  });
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
  speed_ = std::max(0.1f, radius * 0.5f);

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
  waitIdle();
  if (ImGui::GetCurrentContext()) {
    ImGui_ImplVulkan_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
  graph_.reset();
  gpuScene_.reset();
  shaders_.reset();
  Vulkan& v = *vk_;
  if (v.device) {
    destroySwapchain();
    if (v.captureBuffer) vkDestroyBuffer(v.device, v.captureBuffer, nullptr);
    if (v.captureMemory) vkFreeMemory(v.device, v.captureMemory, nullptr);
    if (v.imguiPool) vkDestroyDescriptorPool(v.device, v.imguiPool, nullptr);
    if (v.renderPass) vkDestroyRenderPass(v.device, v.renderPass, nullptr);
    for (uint32_t i = 0; i < kFramesInFlight; ++i) {
      if (v.fences[i]) vkDestroyFence(v.device, v.fences[i], nullptr);
      if (v.acquired[i]) vkDestroySemaphore(v.device, v.acquired[i], nullptr);
    }
    if (v.pool) vkDestroyCommandPool(v.device, v.pool, nullptr);
  }
  device_.reset();  // guidegraph lets go of the viewer's handles, destroying none
  registry_.reset();
  if (v.device) vkDestroyDevice(v.device, nullptr);
  if (v.surface) vkDestroySurfaceKHR(v.instance, v.surface, nullptr);
  if (v.instance) vkDestroyInstance(v.instance, nullptr);
  if (window_) glfwDestroyWindow(window_);
  glfwTerminate();
}

void Viewer::createVulkan() {
  Vulkan& v = *vk_;
  uint32_t glfwCount = 0;
  const char** glfwExtensions = glfwGetRequiredInstanceExtensions(&glfwCount);
  if (!glfwExtensions) throw Error("guidegraph-view: GLFW cannot present with Vulkan here");
  std::vector<const char*> extensions(glfwExtensions, glfwExtensions + glfwCount);
  std::vector<const char*> layers;
  if (options_.validation) {
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "guidegraph-view";
  app.apiVersion = VK_API_VERSION_1_3;
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  info.enabledLayerCount = uint32_t(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = uint32_t(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  check(vkCreateInstance(&info, nullptr, &v.instance), "vkCreateInstance");
  check(glfwCreateWindowSurface(v.instance, window_, nullptr, &v.surface),
        "glfwCreateWindowSurface");

  uint32_t count = 0;
  vkEnumeratePhysicalDevices(v.instance, &count, nullptr);
  std::vector<VkPhysicalDevice> devices(count);
  vkEnumeratePhysicalDevices(v.instance, &count, devices.data());
  const char* env = std::getenv("GUIDEGRAPH_DEVICE");
  std::string selection = env ? env : "auto";
  bool wantCpu = selection == "lavapipe" || selection == "cpu";
  // A device that can present to the window, with one queue for graphics, compute and present.
  int best = -1;
  uint32_t bestFamily = 0;
  for (size_t i = 0; i < devices.size(); ++i) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(devices[i], &p);
    bool cpu = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
    if (wantCpu && !cpu) continue;
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(devices[i], &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(devices[i], &families, props.data());
    for (uint32_t f = 0; f < families; ++f) {
      VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
      VkBool32 present = VK_FALSE;
      vkGetPhysicalDeviceSurfaceSupportKHR(devices[i], f, v.surface, &present);
      if ((props[f].queueFlags & need) != need || !present) continue;
      int score = cpu ? 1 : (p.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU ? 3 : 2);
      if (best < 0 || score > best) {
        best = score;
        v.physical = devices[i];
        bestFamily = f;
      }
      break;
    }
  }
  if (!v.physical) throw Error("guidegraph-view: no Vulkan device can present to the window");
  v.family = bestFamily;
  v.features = std::make_unique<DeviceFeatures>(v.physical);
  if (!v.features->missing().empty()) throw Error("device lacks " + v.features->missing());
  float priority = 1.0f;
  VkDeviceQueueCreateInfo queueInfo{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queueInfo.queueFamilyIndex = v.family;
  queueInfo.queueCount = 1;
  queueInfo.pQueuePriorities = &priority;
  const char* swapchainExtension = VK_KHR_SWAPCHAIN_EXTENSION_NAME;
  VkDeviceCreateInfo deviceInfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  deviceInfo.pNext = v.features->chain();
  deviceInfo.queueCreateInfoCount = 1;
  deviceInfo.pQueueCreateInfos = &queueInfo;
  deviceInfo.enabledExtensionCount = 1;
  deviceInfo.ppEnabledExtensionNames = &swapchainExtension;
  check(vkCreateDevice(v.physical, &deviceInfo, nullptr, &v.device), "vkCreateDevice");
  vkGetDeviceQueue(v.device, v.family, 0, &v.queue);

  VkCommandPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  poolInfo.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  poolInfo.queueFamilyIndex = v.family;
  check(vkCreateCommandPool(v.device, &poolInfo, nullptr, &v.pool), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = v.pool;
  alloc.commandBufferCount = kFramesInFlight;
  check(vkAllocateCommandBuffers(v.device, &alloc, v.cmds), "vkAllocateCommandBuffers");
  for (uint32_t i = 0; i < kFramesInFlight; ++i) {
    VkFenceCreateInfo fence{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    fence.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    check(vkCreateFence(v.device, &fence, nullptr, &v.fences[i]), "vkCreateFence");
    VkSemaphoreCreateInfo sem{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    check(vkCreateSemaphore(v.device, &sem, nullptr, &v.acquired[i]), "vkCreateSemaphore");
  }

  // Surface format: 8-bit UNORM, so the tone mapper's sRGB-encoded bytes reach the screen as
  // they are.
  vkGetPhysicalDeviceSurfaceFormatsKHR(v.physical, v.surface, &count, nullptr);
  std::vector<VkSurfaceFormatKHR> formats(count);
  vkGetPhysicalDeviceSurfaceFormatsKHR(v.physical, v.surface, &count, formats.data());
  v.format = formats.at(0);
  for (const auto& f : formats) {
    if (f.format == VK_FORMAT_B8G8R8A8_UNORM || f.format == VK_FORMAT_R8G8B8A8_UNORM) {
      v.format = f;
      break;
    }
  }
  vkGetPhysicalDeviceSurfacePresentModesKHR(v.physical, v.surface, &count, nullptr);
  std::vector<VkPresentModeKHR> modes(count);
  vkGetPhysicalDeviceSurfacePresentModesKHR(v.physical, v.surface, &count, modes.data());
  v.presentMode = VK_PRESENT_MODE_FIFO_KHR;
  if (!options_.vsync) {
    for (VkPresentModeKHR want : {VK_PRESENT_MODE_MAILBOX_KHR, VK_PRESENT_MODE_IMMEDIATE_KHR}) {
      if (std::find(modes.begin(), modes.end(), want) != modes.end()) {
        v.presentMode = want;
        break;
      }
    }
  }

  // The panel is drawn over the blitted image: load it, then present.
  VkAttachmentDescription color{};
  color.format = v.format.format;
  color.samples = VK_SAMPLE_COUNT_1_BIT;
  color.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
  color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  color.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  color.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  color.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  color.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
  VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  VkSubpassDescription subpass{};
  subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  subpass.colorAttachmentCount = 1;
  subpass.pColorAttachments = &ref;
  VkSubpassDependency dependency{};
  dependency.srcSubpass = VK_SUBPASS_EXTERNAL;
  dependency.dstSubpass = 0;
  dependency.srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dependency.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dependency.dstAccessMask =
      VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  rp.attachmentCount = 1;
  rp.pAttachments = &color;
  rp.subpassCount = 1;
  rp.pSubpasses = &subpass;
  rp.dependencyCount = 1;
  rp.pDependencies = &dependency;
  check(vkCreateRenderPass(v.device, &rp, nullptr, &v.renderPass), "vkCreateRenderPass");
}

void Viewer::createSwapchain() {
  Vulkan& v = *vk_;
  VkSurfaceCapabilitiesKHR caps;
  check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(v.physical, v.surface, &caps),
        "surface capabilities");
  if (caps.currentExtent.width != UINT32_MAX) {
    v.extent = caps.currentExtent;
  } else {
    v.extent = {std::clamp(width_, caps.minImageExtent.width, caps.maxImageExtent.width),
                std::clamp(height_, caps.minImageExtent.height, caps.maxImageExtent.height)};
  }
  v.extent.width = std::max(1u, v.extent.width);
  v.extent.height = std::max(1u, v.extent.height);
  uint32_t images = std::max(caps.minImageCount + 1, 2u);
  if (caps.maxImageCount) images = std::min(images, caps.maxImageCount);
  v.minImages = std::max(2u, caps.minImageCount);
  VkImageUsageFlags usage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    throw Error("guidegraph-view: the surface cannot be a blit destination");
  if (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT)
    usage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  info.surface = v.surface;
  info.minImageCount = images;
  info.imageFormat = v.format.format;
  info.imageColorSpace = v.format.colorSpace;
  info.imageExtent = v.extent;
  info.imageArrayLayers = 1;
  info.imageUsage = usage;
  info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  info.preTransform = caps.currentTransform;
  info.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  if (!(caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR))
    info.compositeAlpha = VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR;
  info.presentMode = v.presentMode;
  info.clipped = VK_TRUE;
  check(vkCreateSwapchainKHR(v.device, &info, nullptr, &v.swapchain), "vkCreateSwapchainKHR");
  uint32_t count = 0;
  vkGetSwapchainImagesKHR(v.device, v.swapchain, &count, nullptr);
  v.images.resize(count);
  vkGetSwapchainImagesKHR(v.device, v.swapchain, &count, v.images.data());
  for (VkImage image : v.images) {
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = image;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = v.format.format;
    view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    VkImageView imageView;
    check(vkCreateImageView(v.device, &view, nullptr, &imageView), "vkCreateImageView");
    v.views.push_back(imageView);
    VkFramebufferCreateInfo fb{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
    fb.renderPass = v.renderPass;
    fb.attachmentCount = 1;
    fb.pAttachments = &imageView;
    fb.width = v.extent.width;
    fb.height = v.extent.height;
    fb.layers = 1;
    VkFramebuffer framebuffer;
    check(vkCreateFramebuffer(v.device, &fb, nullptr, &framebuffer), "vkCreateFramebuffer");
    v.framebuffers.push_back(framebuffer);
    VkSemaphoreCreateInfo sem{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    VkSemaphore done;
    check(vkCreateSemaphore(v.device, &sem, nullptr, &done), "vkCreateSemaphore");
    v.renderDone.push_back(done);
  }
}

void Viewer::destroySwapchain() {
  Vulkan& v = *vk_;
  for (VkFramebuffer f : v.framebuffers) vkDestroyFramebuffer(v.device, f, nullptr);
  for (VkImageView view : v.views) vkDestroyImageView(v.device, view, nullptr);
  for (VkSemaphore s : v.renderDone) vkDestroySemaphore(v.device, s, nullptr);
  v.framebuffers.clear();
  v.views.clear();
  v.renderDone.clear();
  v.images.clear();
  if (v.swapchain) vkDestroySwapchainKHR(v.device, v.swapchain, nullptr);
  v.swapchain = VK_NULL_HANDLE;
}

void Viewer::createUi() {
  Vulkan& v = *vk_;
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside wherever the viewer runs
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForVulkan(window_, true);  // chains to the callbacks set above
  VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 16};
  VkDescriptorPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  poolInfo.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  poolInfo.maxSets = 16;
  poolInfo.poolSizeCount = 1;
  poolInfo.pPoolSizes = &size;
  check(vkCreateDescriptorPool(v.device, &poolInfo, nullptr, &v.imguiPool), "ImGui pool");
  ImGui_ImplVulkan_InitInfo info{};
  info.Instance = v.instance;
  info.PhysicalDevice = v.physical;
  info.Device = v.device;
  info.QueueFamily = v.family;
  info.Queue = v.queue;
  info.DescriptorPool = v.imguiPool;
  info.MinImageCount = v.minImages;
  info.ImageCount = uint32_t(v.images.size());
  info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  info.CheckVkResultFn = imguiCheck;
  ImGui_ImplVulkan_Init(&info, v.renderPass);
  device_->submitAndWait([](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); });
  ImGui_ImplVulkan_DestroyFontUploadObjects();
}

void Viewer::waitIdle() {
  if (vk_ && vk_->device) vkDeviceWaitIdle(vk_->device);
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

void Viewer::resize(uint32_t width, uint32_t height) {
  if (width == 0 || height == 0) return;
  waitIdle();
  width_ = width;
  height_ = height;
  destroySwapchain();
  createSwapchain();
  ImGui_ImplVulkan_SetMinImageCount(vk_->minImages);
  // The graph renders at the swapchain's size, which the surface may round.
  width_ = vk_->extent.width;
  height_ = vk_->extent.height;
  for (Graph* g : {graph_.get(), split_.get()}) {
    if (g && (g->width() != renderWidth() || g->height() != renderHeight()))
      g->resize(renderWidth(), renderHeight());
  }
  resizePending_ = false;
  status_ = "resized to " + std::to_string(width_) + "x" + std::to_string(height_);
}

void Viewer::requestWindowSize(uint32_t width, uint32_t height) {
  glfwSetWindowSize(window_, int(width), int(height));
}

void Viewer::setCamera(const Camera& camera) {
  camera_ = camera;
  glm::vec3 f = camera.forward();
  pitch_ = std::asin(std::clamp(f.y, -1.0f, 1.0f));
  yaw_ = std::atan2(f.x, -f.z);
  orbitTarget_ = camera.target;
  orbitDistance_ = std::max(0.05f, glm::length(camera.target - camera.position));
}

void Viewer::setCameraMode(CameraMode mode) {
  mode_ = mode;
  if (mode == CameraMode::Orbit) setCamera(camera_);  // orbit about the current target
  if (mode == CameraMode::Path) pathTime_ = 0.0f;
}

void Viewer::updateCamera(float seconds) {
  if (mode_ == CameraMode::Path) {
    const CameraPath& path = scene_->cameraPath;
    if (path.empty()) return;
    pathTime_ += seconds;
    float duration = std::max(path.duration(), 1e-3f);
    camera_ = scene_->cameraAt(path.keyframes.front().time + std::fmod(pathTime_, duration));
    return;
  }
  ImGuiIO& io = ImGui::GetIO();
  double x, y;
  glfwGetCursorPos(window_, &x, &y);
  int button = mode_ == CameraMode::Fly ? GLFW_MOUSE_BUTTON_RIGHT : GLFW_MOUSE_BUTTON_LEFT;
  bool down = glfwGetMouseButton(window_, button) == GLFW_PRESS && !io.WantCaptureMouse &&
              !draggingDivider_ && !io.KeyCtrl;
  bool rotated = down && dragging_ && (x != lastX_ || y != lastY_);
  if (rotated) {
    yaw_ += float(x - lastX_) * 0.005f;
    pitch_ = std::clamp(pitch_ - float(y - lastY_) * 0.005f, -1.55f, 1.55f);
  }
  dragging_ = down;
  lastX_ = x;
  lastY_ = y;
  glm::vec3 forward = forwardOf(yaw_, pitch_);
  if (mode_ == CameraMode::Orbit) {
    if (!rotated && !zoomed_) return;
    zoomed_ = false;
    camera_.target = orbitTarget_;
    camera_.position = orbitTarget_ - forward * orbitDistance_;
    return;
  }
  glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
  glm::vec3 move(0.0f);
  if (!io.WantCaptureKeyboard) {
    auto key = [&](int k) { return glfwGetKey(window_, k) == GLFW_PRESS ? 1.0f : 0.0f; };
    move += forward * (key(GLFW_KEY_W) - key(GLFW_KEY_S));
    move += right * (key(GLFW_KEY_D) - key(GLFW_KEY_A));
    move += camera_.up * (key(GLFW_KEY_E) - key(GLFW_KEY_Q));
    if (key(GLFW_KEY_LEFT_SHIFT) > 0.0f) move *= 5.0f;
  }
  // Untouched controls leave the camera exactly as it was (a scene camera stays bit-exact).
  if (!down && move == glm::vec3(0.0f) && !rotated) return;
  camera_.position += move * speed_ * seconds;
  camera_.target = camera_.position + forward;
}

void Viewer::screenshot(const std::filesystem::path& stem) {
  waitIdle();
  if (stem.has_parent_path()) std::filesystem::create_directories(stem.parent_path());
  Texture& shown = graph_->texture(displayed_);
  saveTexture(*device_, shown, stem.string() + ".exr");
  saveTexture(*device_, shown, stem.string() + ".png");
  status_ = "saved " + stem.string() + ".exr and .png";
}

std::vector<float> Viewer::capturePresented() {
  Vulkan& v = *vk_;
  VkDeviceSize bytes = VkDeviceSize(v.extent.width) * v.extent.height * 4;
  if (!v.captureBuffer || v.captureExtent.width != v.extent.width ||
      v.captureExtent.height != v.extent.height) {
    waitIdle();
    if (v.captureBuffer) vkDestroyBuffer(v.device, v.captureBuffer, nullptr);
    if (v.captureMemory) vkFreeMemory(v.device, v.captureMemory, nullptr);
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    check(vkCreateBuffer(v.device, &info, nullptr, &v.captureBuffer), "capture buffer");
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(v.device, v.captureBuffer, &req);
    v.captureMemory = device_->allocate(
        req, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    vkBindBufferMemory(v.device, v.captureBuffer, v.captureMemory, 0);
    check(vkMapMemory(v.device, v.captureMemory, 0, VK_WHOLE_SIZE, 0, &v.captureMapped), "map");
    v.captureExtent = v.extent;
  }
  v.captureNext = true;
  while (v.captureNext) {
    if (!frame()) throw Error("the window closed before the capture");
  }
  waitIdle();
  const uint8_t* p = static_cast<const uint8_t*>(v.captureMapped);
  bool bgr =
      v.format.format == VK_FORMAT_B8G8R8A8_UNORM || v.format.format == VK_FORMAT_B8G8R8A8_SRGB;
  std::vector<float> out(static_cast<size_t>(bytes));
  for (size_t i = 0; i < out.size(); i += 4) {
    out[i + 0] = float(p[i + (bgr ? 2 : 0)]) / 255.0f;
    out[i + 1] = float(p[i + 1]) / 255.0f;
    out[i + 2] = float(p[i + (bgr ? 0 : 2)]) / 255.0f;
    out[i + 3] = float(p[i + 3]) / 255.0f;
  }
  return out;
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
    barrier(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
            VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
            VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {v.extent.width, v.extent.height, 1};
    vkCmdCopyImageToBuffer(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, v.captureBuffer, 1,
                           &region);
    barrier(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
            VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT, 0,
            VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
            VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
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
