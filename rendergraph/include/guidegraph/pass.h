// The pass interface (after Falcor's RenderPass): a pass declares its ports in reflect(),
// builds pipelines in compile() once sizes are known, and records commands in execute().
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "guidegraph/format.h"
#include "guidegraph/params.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"

namespace guidegraph {

class Device;
class ShaderLibrary;
class SceneResources;

enum class PortDirection { Input, Output, Internal };

// How a pass touches a texture; the graph derives usage flags, layouts and barriers from it.
enum class TextureUse { Storage, Sampled, ColorAttachment, DepthAttachment };

struct PortDesc {
  std::string name;
  PortDirection direction = PortDirection::Input;
  ResourceKind kind = ResourceKind::Texture;
  std::string doc;
  Format format = Format::Unknown;  // inputs: Unknown accepts any
  TextureUse use = TextureUse::Storage;
  // Texture size: `scale` times the graph's frame size, unless fixedWidth/Height are set.
  float scale = 1.0f;
  uint32_t fixedWidth = 0;
  uint32_t fixedHeight = 0;
  // Textures: array layers (> 1: a 2D array texture, image2DArray in GLSL). An edge's two
  // ends must agree.
  uint32_t layers = 1;
  // Buffers: bytesPerPixel * frame pixels + fixedBytes.
  uint64_t bytesPerPixel = 0;
  uint64_t fixedBytes = 0;
  bool optional = false;
  // Inputs only: declared, but not read with the pass's current parameters (a switch turned
  // off). Its edge neither needs the producer (so it may be culled) nor must be connected.
  bool ignored = false;
  // Internals only: keep contents across frames (accumulators); otherwise transient.
  bool persistent = false;
};

class PortBuilder {
 public:
  explicit PortBuilder(PortDesc& desc) : desc_(desc) {}
  PortBuilder& format(Format f) {
    desc_.format = f;
    return *this;
  }
  PortBuilder& use(TextureUse u) {
    desc_.use = u;
    return *this;
  }
  PortBuilder& scale(float s) {
    desc_.scale = s;
    return *this;
  }
  PortBuilder& fixedSize(uint32_t w, uint32_t h) {
    desc_.fixedWidth = w;
    desc_.fixedHeight = h;
    return *this;
  }
  PortBuilder& layers(uint32_t n) {
    desc_.layers = n < 1 ? 1 : n;
    return *this;
  }
  PortBuilder& bytesPerPixel(uint64_t b) {
    desc_.bytesPerPixel = b;
    return *this;
  }
  PortBuilder& bytes(uint64_t b) {
    desc_.fixedBytes = b;
    return *this;
  }
  PortBuilder& optional(bool o = true) {
    desc_.optional = o;
    return *this;
  }
  PortBuilder& ignored(bool i = true) {
    desc_.ignored = i;
    return *this;
  }
  PortBuilder& persistent(bool p = true) {
    desc_.persistent = p;
    return *this;
  }

 private:
  PortDesc& desc_;
};

// What a graph knows when it reflects its passes, for the few passes whose ports depend on it
// (GBuffer's method "auto"). Everything is null / 0 where ports are listed without a graph
// (`guidegraph passes`).
struct ReflectContext {
  const Device* device = nullptr;
  const SceneResources* scene = nullptr;
  uint32_t width = 0;
  uint32_t height = 0;
};

class Reflection {
 public:
  explicit Reflection(const ReflectContext& context = {}) : context_(context) {}
  const ReflectContext& context() const { return context_; }

  PortBuilder addInput(std::string name, std::string doc);
  PortBuilder addOutput(std::string name, std::string doc);
  PortBuilder addInternal(std::string name, std::string doc);
  PortBuilder addInputBuffer(std::string name, std::string doc);
  PortBuilder addOutputBuffer(std::string name, std::string doc);
  PortBuilder addInternalBuffer(std::string name, std::string doc);

  const std::vector<PortDesc>& ports() const { return ports_; }
  const PortDesc* find(const std::string& name) const;

 private:
  PortBuilder add(std::string name, std::string doc, PortDirection dir, ResourceKind kind);
  ReflectContext context_;
  std::vector<PortDesc> ports_;
};

struct CompileContext {
  Device& device;
  ShaderLibrary& shaders;
  uint32_t width;
  uint32_t height;
  // The scene the graph renders, or null; its feature defines are already in `defines`.
  const SceneResources* scene;
  // Defines every pass of this graph compiles with (scene features, graph-wide switches).
  ShaderDefines defines;
  // Formats of the resources connected to this pass's inputs (Unknown when unconnected).
  std::vector<std::pair<std::string, Format>> inputFormats;
  Format inputFormat(const std::string& port) const;
};

class ExecuteContext {
 public:
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  uint64_t frame = 0;  // frames since the graph was compiled or reset
  uint32_t seed = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  const SceneResources* scene = nullptr;
  // This frame's cameras and counters (passes/common/frame.glsl), bound as "frameData".
  Buffer* frameData = nullptr;

  // The resource bound to a port; throws if the port is unknown or an optional input is
  // unconnected (check has() first).
  Texture& texture(const std::string& port) const;
  Buffer& buffer(const std::string& port) const;
  bool has(const std::string& port) const;
  // Binds by name what `program` declares: each port of this pass (its shader variable
  // carries the port's name, with a trailing underscore where GLSL reserves the name:
  // input_, output_; see shaderVariableOf), "frameData", and the scene's buffers and textures.
  // Ports the program does not declare, and optional inputs left unconnected, are skipped; a
  // descriptor nothing here names is left for program.set (and is an error at dispatch if never
  // set).
  void bind(ShaderProgram& program) const;
  // False on the first frame after compile/reset for inputs fed by a history edge: the
  // texture is cleared and the pass must start over.
  bool historyValid(const std::string& port) const;
  // True on the first frame after compile or an explicit reset.
  bool resetRequested() const { return reset_; }

  // Makes a resource ready for a use (the graph already did so for each port's declared use;
  // passes call this only when one resource changes role within the pass).
  void prepare(Texture& texture, const ResourceState& state, bool discard = false) const;
  void prepare(Buffer& buffer, const ResourceState& state) const;

  // Ends a stage of this pass named `name` (copied): a GPU timestamp after the commands
  // recorded so far, so the stage spans from the previous mark (or the pass's start) to here.
  // Graph::lastTimings() reports each pass's stages, in order, in PassTiming::stages. A frame
  // holds at most kMaxStageMarks marks over all passes; later ones are dropped (with one
  // warning on stderr per graph). Without device timestamps a mark does nothing.
  void markStage(const char* name) const {
    if (markStage_) markStage_(name);
  }

 private:
  friend class Graph;
  std::function<void(const char*)> markStage_;
  struct Binding {
    std::string port;
    Texture* texture = nullptr;
    Buffer* buffer = nullptr;
    bool historyValid = true;
  };
  std::vector<Binding> bindings_;
  bool reset_ = false;
  const Binding* findBinding(const std::string& port) const;
};

// The GLSL variable a port binds to: the port's name, or the name followed by "_" where GLSL
// reserves it ("input" binds to input_).
std::string shaderVariableOf(const std::string& port);

class RenderPass {
 public:
  virtual ~RenderPass() = default;

  // Declares ports. Cheap and side-effect free: may be called many times.
  virtual void reflect(Reflection& reflection) const = 0;
  // Builds pipelines for the compiled graph's sizes and defines; throws guidegraph::Error.
  virtual void compile(CompileContext&) {}
  // Records this frame's commands into ctx.cmd.
  virtual void execute(ExecuteContext& ctx) = 0;
  // Drops temporal state (accumulation, history) on the next execute.
  virtual void reset() {}

  const std::string& name() const { return name_; }
  const std::string& type() const { return type_; }
  const Params& params() const { return params_; }
  Params& params() { return params_; }

 private:
  friend class Graph;
  friend class PassRegistry;
  std::string name_;
  std::string type_;
  Params params_;
};

}  // namespace guidegraph
