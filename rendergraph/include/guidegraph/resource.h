// GPU resources owned by the graph: 2D textures and storage buffers. Passes never create
// them; they declare ports and receive these through the ExecuteContext.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "guidegraph/format.h"

namespace guidegraph {

VkFormat toVkFormat(Format format);

class Device;

// Where a resource was last used, so the graph can insert the barrier the next use needs.
struct ResourceState {
  VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;
  VkPipelineStageFlags2 stage = VK_PIPELINE_STAGE_2_NONE;
  VkAccessFlags2 access = VK_ACCESS_2_NONE;
};

class Texture {
 public:
  std::string name;
  Format format = Format::Unknown;
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t layers = 1;  // > 1: a 2D array texture (the scene's texture atlas)
  VkImage image = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkImageUsageFlags usage = 0;
  VkSampler sampler = VK_NULL_HANDLE;  // for sampled use; null: the program's linear clamp
  ResourceState state;

  VkImageAspectFlags aspect() const;
  uint64_t sizeBytes() const { return uint64_t(width) * height * layers * bytesPerTexel(format); }
};

class Buffer {
 public:
  std::string name;
  VkBuffer buffer = VK_NULL_HANDLE;
  uint64_t size = 0;
  ResourceState state;
};

// A buffer in host-visible, coherent memory, mapped for its whole life and zero-filled:
// staging for uploads and readbacks, and storage the host reads directly (tests, bench).
class HostBuffer {
 public:
  HostBuffer(Device& device, uint64_t bytes, std::string name = "host");
  ~HostBuffer();
  HostBuffer(const HostBuffer&) = delete;
  HostBuffer& operator=(const HostBuffer&) = delete;

  Buffer& buffer() { return buffer_; }
  uint64_t size() const { return buffer_.size; }
  void* data() { return mapped_; }

  template <typename T>
  std::span<T> view() {
    return {static_cast<T*>(mapped_), size_t(buffer_.size / sizeof(T))};
  }
  template <typename T>
  void write(std::span<const T> values) {
    writeBytes(values.data(), values.size_bytes());
  }
  template <typename T>
  std::vector<T> read(size_t count) const {
    std::vector<T> values(count);
    readBytes(values.data(), count * sizeof(T));
    return values;
  }

 private:
  void writeBytes(const void* data, size_t bytes);
  void readBytes(void* data, size_t bytes) const;
  Device& device_;
  Buffer buffer_;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  void* mapped_ = nullptr;
};

// Records a barrier that makes `texture` ready for the given use; a no-op when nothing is
// needed. `discard` allows the old contents to be dropped (first use of an aliased texture).
void transitionTexture(VkCommandBuffer cmd, Texture& texture, const ResourceState& next,
                       bool discard = false);
void transitionBuffer(VkCommandBuffer cmd, Buffer& buffer, const ResourceState& next);

// Common uses.
ResourceState storageRead();
ResourceState shaderReadAnyStage();  // static data read by every kind of shader
ResourceState storageWrite();        // read-write storage image / buffer in a compute shader
ResourceState colorAttachmentWrite();
ResourceState depthAttachmentWrite();
ResourceState transferSource();
ResourceState transferDestination();

// Copies a texture to host memory as floats (channelCount(format) per texel, rows top first,
// layer after layer).
// Unorm formats are returned in [0, 1]; integer formats as their values.
std::vector<float> readTexture(Device& device, Texture& texture);
// Fills the texture from floats laid out as readTexture returns them.
void writeTexture(Device& device, Texture& texture, const std::vector<float>& texels);
// Copies a whole device buffer to host memory (as many whole T as it holds).
std::vector<uint8_t> readBufferBytes(Device& device, Buffer& buffer);
template <typename T>
std::vector<T> readBuffer(Device& device, Buffer& buffer) {
  std::vector<uint8_t> bytes = readBufferBytes(device, buffer);
  std::vector<T> values(bytes.size() / sizeof(T));
  std::memcpy(values.data(), bytes.data(), values.size() * sizeof(T));
  return values;
}

}  // namespace guidegraph
