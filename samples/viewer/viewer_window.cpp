// The viewer's window and swapchain: the GLFW window and its input callbacks, the Vulkan
// instance and device guidegraph adopts (docs/embedding.md), the swapchain and its resizing,
// and ImGui's GLFW and Vulkan backends.
#include "viewer_window.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "guidegraph/error.h"
#include "guidegraph/graph.h"

namespace guidegraph::viewer {
namespace {

void imguiCheck(VkResult result) {
  if (result != VK_SUCCESS)
    std::fprintf(stderr, "guidegraph-view: ImGui Vulkan error %d\n", result);
}

}  // namespace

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

void Viewer::createWindow() {
  if (!glfwInit()) throw Error("guidegraph-view: cannot initialise GLFW (is DISPLAY set?)");
  vk_->glfwStarted = true;
  if (!glfwVulkanSupported()) throw Error("guidegraph-view: GLFW finds no Vulkan loader");
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  window_ =
      glfwCreateWindow(int(options_.width), int(options_.height), "guidegraph", nullptr, nullptr);
  if (!window_) throw Error("guidegraph-view: cannot open a window");
  vk_->window = window_;  // vk_ destroys it, after the surface
  glfwSetWindowUserPointer(window_, this);
  glfwSetFramebufferSizeCallback(window_, [](GLFWwindow* w, int, int) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(w))->resizePending_ = true;
  });
  glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) {
    auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
    self->controller_.scroll(dy);
  });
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
  std::vector<const char*> deviceExtensions = v.features->extensions();
  deviceExtensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  VkDeviceCreateInfo deviceInfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  deviceInfo.pNext = v.features->chain();
  deviceInfo.queueCreateInfoCount = 1;
  deviceInfo.pQueueCreateInfos = &queueInfo;
  deviceInfo.enabledExtensionCount = uint32_t(deviceExtensions.size());
  deviceInfo.ppEnabledExtensionNames = deviceExtensions.data();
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
  vk_->destroySwapchain();
}

void Viewer::Vulkan::destroySwapchain() {
  for (VkFramebuffer f : framebuffers) vkDestroyFramebuffer(device, f, nullptr);
  for (VkImageView view : views) vkDestroyImageView(device, view, nullptr);
  for (VkSemaphore s : renderDone) vkDestroySemaphore(device, s, nullptr);
  framebuffers.clear();
  views.clear();
  renderDone.clear();
  images.clear();
  if (swapchain) vkDestroySwapchainKHR(device, swapchain, nullptr);
  swapchain = VK_NULL_HANDLE;
}

Viewer::Vulkan::~Vulkan() {
  if (device) {
    vkDeviceWaitIdle(device);
    destroySwapchain();
    if (captureBuffer) vkDestroyBuffer(device, captureBuffer, nullptr);
    if (captureMemory) vkFreeMemory(device, captureMemory, nullptr);
    if (imguiPool) vkDestroyDescriptorPool(device, imguiPool, nullptr);
    if (renderPass) vkDestroyRenderPass(device, renderPass, nullptr);
    for (uint32_t i = 0; i < kFramesInFlight; ++i) {
      if (fences[i]) vkDestroyFence(device, fences[i], nullptr);
      if (acquired[i]) vkDestroySemaphore(device, acquired[i], nullptr);
    }
    if (pool) vkDestroyCommandPool(device, pool, nullptr);
    vkDestroyDevice(device, nullptr);
  }
  if (surface) vkDestroySurfaceKHR(instance, surface, nullptr);
  if (instance) vkDestroyInstance(instance, nullptr);
  if (window) glfwDestroyWindow(window);
  if (glfwStarted) glfwTerminate();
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

}  // namespace guidegraph::viewer
