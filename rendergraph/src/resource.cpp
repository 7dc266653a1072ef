#include "guidegraph/resource.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "guidegraph/device.h"
#include "half.h"

namespace guidegraph {

VkImageAspectFlags Texture::aspect() const {
  return isDepthFormat(format) ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT;
}

namespace {

constexpr VkAccessFlags2 kWriteAccess =
    VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT |
    VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
    VK_ACCESS_2_HOST_WRITE_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT;

bool writes(VkAccessFlags2 access) {
  return (access & kWriteAccess) != 0;
}

}  // namespace

ResourceState storageRead() {
  return {VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
          VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_SAMPLED_READ_BIT};
}
ResourceState shaderReadAnyStage() {
  return {VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT,
          VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_SAMPLED_READ_BIT};
}
ResourceState storageWrite() {
  return {VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
          VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT};
}
ResourceState colorAttachmentWrite() {
  return {VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
          VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT};
}
ResourceState depthAttachmentWrite() {
  return {
      VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
      VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
      VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
          VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT};
}
ResourceState transferSource() {
  return {VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT,
          VK_ACCESS_2_TRANSFER_READ_BIT};
}
ResourceState transferDestination() {
  return {VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT,
          VK_ACCESS_2_TRANSFER_WRITE_BIT};
}

void transitionTexture(VkCommandBuffer cmd, Texture& texture, const ResourceState& next,
                       bool discard) {
  ResourceState& prev = texture.state;
  bool layoutChange = discard || prev.layout != next.layout;
  // Read after read in the same layout needs no barrier; everything else does.
  if (!layoutChange && !writes(prev.access) && !writes(next.access)) {
    prev.stage |= next.stage;
    prev.access |= next.access;
    return;
  }
  VkImageMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  // An aliased texture's first use must also wait for the previous alias's last use, which
  // could be any earlier pass: hence all commands.
  barrier.srcStageMask = discard ? VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT
                                 : (prev.stage ? prev.stage : VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT);
  barrier.srcAccessMask = discard ? VK_ACCESS_2_MEMORY_WRITE_BIT : (prev.access & kWriteAccess);
  barrier.dstStageMask = next.stage;
  barrier.dstAccessMask = next.access;
  barrier.oldLayout = discard ? VK_IMAGE_LAYOUT_UNDEFINED : prev.layout;
  barrier.newLayout = next.layout;
  barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.image = texture.image;
  barrier.subresourceRange = {texture.aspect(), 0, 1, 0, texture.layers};
  VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dependency.imageMemoryBarrierCount = 1;
  dependency.pImageMemoryBarriers = &barrier;
  vkCmdPipelineBarrier2(cmd, &dependency);
  prev = next;
}

void transitionBuffer(VkCommandBuffer cmd, Buffer& buffer, const ResourceState& next) {
  ResourceState& prev = buffer.state;
  if (!writes(prev.access) && !writes(next.access)) {
    prev.stage |= next.stage;
    prev.access |= next.access;
    return;
  }
  VkBufferMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
  barrier.srcStageMask = prev.stage ? prev.stage : VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT;
  barrier.srcAccessMask = prev.access & kWriteAccess;
  barrier.dstStageMask = next.stage;
  barrier.dstAccessMask = next.access;
  barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.buffer = buffer.buffer;
  barrier.offset = 0;
  barrier.size = VK_WHOLE_SIZE;
  VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dependency.bufferMemoryBarrierCount = 1;
  dependency.pBufferMemoryBarriers = &barrier;
  vkCmdPipelineBarrier2(cmd, &dependency);
  prev = {VK_IMAGE_LAYOUT_UNDEFINED, next.stage, next.access};
}

namespace {

VkBufferImageCopy fullCopy(const Texture& texture) {
  VkBufferImageCopy region{};
  region.imageSubresource = {texture.aspect(), 0, 0, texture.layers};
  region.imageExtent = {texture.width, texture.height, 1};
  return region;
}

float decodeComponent(Format format, const uint8_t* texel, uint32_t c) {
  switch (format) {
    case Format::RGBA32F:
    case Format::RG32F:
    case Format::R32F:
    case Format::D32F: {
      float v;
      std::memcpy(&v, texel + 4 * c, 4);
      return v;
    }
    case Format::RGBA16F:
    case Format::RG16F:
    case Format::R16F: {
      uint16_t h;
      std::memcpy(&h, texel + 2 * c, 2);
      return halfToFloat(h);
    }
    case Format::RGBA8Unorm:
      return texel[c] / 255.0f;
    case Format::R32Uint:
    case Format::RG32Uint:
    case Format::RGBA32Uint: {
      uint32_t u;
      std::memcpy(&u, texel + 4 * c, 4);
      return float(u);
    }
    case Format::Unknown:
      break;
  }
  return 0.0f;
}

void encodeComponent(Format format, uint8_t* texel, uint32_t c, float v) {
  switch (format) {
    case Format::RGBA32F:
    case Format::RG32F:
    case Format::R32F:
    case Format::D32F:
      std::memcpy(texel + 4 * c, &v, 4);
      break;
    case Format::RGBA16F:
    case Format::RG16F:
    case Format::R16F: {
      uint16_t h = floatToHalf(v);
      std::memcpy(texel + 2 * c, &h, 2);
      break;
    }
    case Format::RGBA8Unorm:
      texel[c] = uint8_t(std::lround(std::fmin(std::fmax(v, 0.0f), 1.0f) * 255.0f));
      break;
    case Format::R32Uint:
    case Format::RG32Uint:
    case Format::RGBA32Uint: {
      uint32_t u = uint32_t(std::fmax(v, 0.0f));
      std::memcpy(texel + 4 * c, &u, 4);
      break;
    }
    case Format::Unknown:
      break;
  }
}

}  // namespace

HostBuffer::HostBuffer(Device& device, uint64_t bytes, std::string name) : device_(device) {
  buffer_.name = std::move(name);
  buffer_.size = std::max<uint64_t>(bytes, 16);
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = buffer_.size;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  vkCheck(vkCreateBuffer(device.handle(), &info, nullptr, &buffer_.buffer), "vkCreateBuffer");
  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(device.handle(), buffer_.buffer, &requirements);
  memory_ = device.allocate(
      requirements, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
  vkCheck(vkBindBufferMemory(device.handle(), buffer_.buffer, memory_, 0), "vkBindBufferMemory");
  vkCheck(vkMapMemory(device.handle(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
  std::memset(mapped_, 0, buffer_.size);
}

HostBuffer::~HostBuffer() {
  vkUnmapMemory(device_.handle(), memory_);
  vkDestroyBuffer(device_.handle(), buffer_.buffer, nullptr);
  vkFreeMemory(device_.handle(), memory_, nullptr);
}

void HostBuffer::writeBytes(const void* data, size_t bytes) {
  if (bytes > buffer_.size)
    throw Error(buffer_.name + ": writing " + std::to_string(bytes) + " bytes into " +
                std::to_string(buffer_.size));
  std::memcpy(mapped_, data, bytes);
}

void HostBuffer::readBytes(void* data, size_t bytes) const {
  if (bytes > buffer_.size)
    throw Error(buffer_.name + ": reading " + std::to_string(bytes) + " bytes from " +
                std::to_string(buffer_.size));
  std::memcpy(data, mapped_, bytes);
}

std::vector<uint8_t> readBufferBytes(Device& device, Buffer& buffer) {
  HostBuffer staging(device, buffer.size, "staging");
  device.submitAndWait([&](VkCommandBuffer cmd) {
    transitionBuffer(cmd, buffer, transferSource());
    VkBufferCopy region{0, 0, buffer.size};
    vkCmdCopyBuffer(cmd, buffer.buffer, staging.buffer().buffer, 1, &region);
    transitionBuffer(
        cmd, staging.buffer(),
        {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_READ_BIT});
  });
  return staging.read<uint8_t>(size_t(buffer.size));
}

std::vector<float> readTexture(Device& device, Texture& texture) {
  HostBuffer staging(device, texture.sizeBytes(), "staging");
  ResourceState before = texture.state;
  device.submitAndWait([&](VkCommandBuffer cmd) {
    transitionTexture(cmd, texture, transferSource());
    VkBufferImageCopy region = fullCopy(texture);
    vkCmdCopyImageToBuffer(cmd, texture.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           staging.buffer().buffer, 1, &region);
    // Return to the layout the graph expects to find it in.
    if (before.layout != VK_IMAGE_LAYOUT_UNDEFINED) transitionTexture(cmd, texture, before);
  });
  uint32_t channels = channelCount(texture.format);
  uint32_t stride = bytesPerTexel(texture.format);
  size_t texels = size_t(texture.width) * texture.height * texture.layers;
  std::vector<float> out(texels * channels);
  const auto* bytes = static_cast<const uint8_t*>(staging.data());
  for (size_t i = 0; i < texels; ++i) {
    for (uint32_t c = 0; c < channels; ++c) {
      out[i * channels + c] = decodeComponent(texture.format, bytes + i * stride, c);
    }
  }
  return out;
}

void writeTexture(Device& device, Texture& texture, const std::vector<float>& texels) {
  uint32_t channels = channelCount(texture.format);
  size_t count = size_t(texture.width) * texture.height * texture.layers;
  if (texels.size() != count * channels) {
    throw Error("writeTexture(" + texture.name + "): expected " + std::to_string(count * channels) +
                " values, got " + std::to_string(texels.size()));
  }
  HostBuffer staging(device, texture.sizeBytes(), "staging");
  auto* bytes = static_cast<uint8_t*>(staging.data());
  uint32_t stride = bytesPerTexel(texture.format);
  for (size_t i = 0; i < count; ++i) {
    for (uint32_t c = 0; c < channels; ++c) {
      encodeComponent(texture.format, bytes + i * stride, c, texels[i * channels + c]);
    }
  }
  ResourceState before = texture.state;
  device.submitAndWait([&](VkCommandBuffer cmd) {
    transitionTexture(cmd, texture, transferDestination(), true);
    VkBufferImageCopy region = fullCopy(texture);
    vkCmdCopyBufferToImage(cmd, staging.buffer().buffer, texture.image,
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    transitionTexture(cmd, texture,
                      before.layout != VK_IMAGE_LAYOUT_UNDEFINED ? before : storageRead());
  });
}

}  // namespace guidegraph
