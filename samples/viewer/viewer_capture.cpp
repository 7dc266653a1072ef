// The viewer's captures: screenshots of the displayed output (EXR and PNG) and the presented
// image copied back to the host, as the tests compare it with a headless render.
#include <cstdint>
#include <string>

#include "guidegraph/error.h"
#include "guidegraph/image_io.h"
#include "guidegraph/resource.h"
#include "viewer_window.h"

namespace guidegraph::viewer {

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

// In the frame that captures: after the blit, the swapchain image goes to the capture buffer,
// then on to the panel's render pass (which capturePresented's frame leaves empty).
void Viewer::recordCaptureCopy(uint32_t imageIndex) {
  Vulkan& v = *vk_;
  VkCommandBuffer cmd = v.cmds[v.frame % kFramesInFlight];
  VkImage target = v.images[imageIndex];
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
}

}  // namespace guidegraph::viewer
