#include "guidegraph/pass.h"

#include <set>

#include "guidegraph/error.h"
#include "guidegraph/scene_resources.h"

namespace guidegraph {

PortBuilder Reflection::add(std::string name, std::string doc, PortDirection dir,
                            ResourceKind kind) {
  PortDesc desc;
  desc.name = std::move(name);
  desc.doc = std::move(doc);
  desc.direction = dir;
  desc.kind = kind;
  ports_.push_back(std::move(desc));
  return PortBuilder(ports_.back());
}

PortBuilder Reflection::addInput(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Input, ResourceKind::Texture);
}
PortBuilder Reflection::addOutput(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Output, ResourceKind::Texture);
}
PortBuilder Reflection::addInternal(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Internal, ResourceKind::Texture);
}
PortBuilder Reflection::addInputBuffer(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Input, ResourceKind::Buffer);
}
PortBuilder Reflection::addOutputBuffer(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Output, ResourceKind::Buffer);
}
PortBuilder Reflection::addInternalBuffer(std::string name, std::string doc) {
  return add(std::move(name), std::move(doc), PortDirection::Internal, ResourceKind::Buffer);
}

const PortDesc* Reflection::find(const std::string& name) const {
  for (const auto& p : ports_) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

Format CompileContext::inputFormat(const std::string& port) const {
  for (const auto& [name, format] : inputFormats) {
    if (name == port) return format;
  }
  return Format::Unknown;
}

const ExecuteContext::Binding* ExecuteContext::findBinding(const std::string& port) const {
  for (const auto& b : bindings_) {
    if (b.port == port) return &b;
  }
  return nullptr;
}

bool ExecuteContext::has(const std::string& port) const {
  return findBinding(port) != nullptr;
}

Texture& ExecuteContext::texture(const std::string& port) const {
  const Binding* b = findBinding(port);
  if (!b || !b->texture) throw Error("port '" + port + "' has no texture bound");
  return *b->texture;
}

Buffer& ExecuteContext::buffer(const std::string& port) const {
  const Binding* b = findBinding(port);
  if (!b || !b->buffer) throw Error("port '" + port + "' has no buffer bound");
  return *b->buffer;
}

std::string shaderVariableOf(const std::string& port) {
  // The words GLSL reserves that make plausible port names.
  static const std::set<std::string> kReserved = {"input",  "output", "filter",  "sample",
                                                  "common", "active", "resource"};
  return kReserved.count(port) ? port + "_" : port;
}

void ExecuteContext::bind(ShaderProgram& program) const {
  for (const Binding& b : bindings_) {
    std::string variable = shaderVariableOf(b.port);
    if (!program.has(variable)) continue;
    if (b.texture) program.set(variable, *b.texture);
    if (b.buffer) program.set(variable, *b.buffer);
  }
  if (frameData && program.has("frameData")) program.set("frameData", *frameData);
  if (scene) scene->bind(program);
}

bool ExecuteContext::historyValid(const std::string& port) const {
  const Binding* b = findBinding(port);
  return b && b->historyValid;
}

void ExecuteContext::prepare(Texture& texture, const ResourceState& state, bool discard) const {
  transitionTexture(cmd, texture, state, discard);
}

void ExecuteContext::prepare(Buffer& buffer, const ResourceState& state) const {
  transitionBuffer(cmd, buffer, state);
}

}  // namespace guidegraph
