// The viewer's window-system side, shared by its sources (not part of viewer.h): the Vulkan
// objects the viewer owns besides guidegraph's (instance, device, surface, swapchain, frame
// sync, the panel's render pass) and the helpers that record into its command buffers.
#pragma once

#include <vulkan/vulkan.h>

#include <functional>
#include <memory>
#include <vector>

#include "guidegraph/device.h"
#include "viewer.h"

namespace guidegraph::viewer {

// Owns the window and every Vulkan handle the viewer created, and destroys them in its
// destructor. Viewer declares it before guidegraph's Device and everything built on it, so
// members are destroyed in the right order without a hand-written sequence in ~Viewer: the
// graphs and the GPU scene first, then guidegraph's Device, then these handles.
struct Viewer::Vulkan {
  Vulkan() = default;
  ~Vulkan();
  Vulkan(const Vulkan&) = delete;
  Vulkan& operator=(const Vulkan&) = delete;
  void destroySwapchain();

  bool glfwStarted = false;
  GLFWwindow* window = nullptr;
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

inline void check(VkResult result, const char* what) {
  vkCheck(result, what);
}

// A layout transition of one colour image (a swapchain image), with its stages and accesses.
void barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to,
             VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
             VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess);

}  // namespace guidegraph::viewer
