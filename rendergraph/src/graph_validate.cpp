// Graph compilation, first phase: the passes of a GraphDesc instantiated and reflected, every
// edge checked against their ports, passes that feed no output culled, the rest ordered.
#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>

#include "graph_impl.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"

namespace guidegraph {

Node& Graph::Impl::node(const std::string& name, const std::string& path) {
  for (Node& n : nodes) {
    if (n.desc.name == name) return n;
  }
  std::string known;
  for (const Node& n : nodes) known += (known.empty() ? "" : ", ") + n.desc.name;
  fail(path, "no pass named '" + name + "' (passes are: " + known + ")");
}

const PortDesc& Graph::Impl::port(Node& n, const std::string& portName, PortDirection want,
                                  const std::string& path) {
  const PortDesc* p = n.reflection.find(portName);
  const char* wantName = want == PortDirection::Input ? "input" : "output";
  std::string known;
  for (const PortDesc& d : n.reflection.ports()) {
    if (d.direction == want) known += (known.empty() ? "" : ", ") + d.name;
  }
  if (!p || p->direction == PortDirection::Internal) {
    fail(path, "pass '" + n.desc.name + "' (" + n.desc.type + ") has no " + wantName + " '" +
                   portName + "' (its " + wantName + "s: " + (known.empty() ? "none" : known) +
                   ")");
  }
  if (p->direction != want) {
    fail(path, "'" + n.desc.name + "." + portName + "' is an " +
                   (want == PortDirection::Input ? "output" : "input") + "; expected an " +
                   wantName + " here (its " + wantName + "s: " + (known.empty() ? "none" : known) +
                   ")");
  }
  return *p;
}

namespace {

// Relative Path parameters of a graph file name files beside it, so a graph and its images
// move together; a GraphDesc without a file leaves them relative to the working directory.
Json resolvePaths(const ParamSchema& schema, const Json& params, const std::string& graphFile) {
  if (graphFile.empty()) return params;
  Json resolved = params;
  for (auto it = resolved.begin(); it != resolved.end(); ++it) {
    const ParamDesc* d = schema.find(it.key());
    if (!d || d->type != ParamType::Path || it->get_ref<const std::string&>().empty()) continue;
    std::filesystem::path path = it->get<std::string>();
    if (path.is_relative())
      *it = (std::filesystem::path(graphFile).parent_path() / path).lexically_normal().string();
  }
  return resolved;
}

}  // namespace

void Graph::Impl::build(const GraphDesc& desc) {
  for (const GraphDesc::Pass& p : desc.passes) {
    if (!registry.find(p.type) && !registry.tryLoadPluginFor(p.type)) {
      std::string known;
      for (const PassInfo* info : registry.all()) known += (known.empty() ? "" : ", ") + info->type;
      fail(p.path + ".type", "unknown pass type '" + p.type + "' (registered: " +
                                 (known.empty() ? "none; is the plugin folder missing?" : known) +
                                 ")");
    }
    const ParamSchema& schema = registry.find(p.type)->schema;
    Node n;
    n.desc = p;
    n.pass = registry.create(p.type, p.name, resolvePaths(schema, p.params, desc.file),
                             file + ": " + p.path + ".params");
    n.reflection = Reflection({&device, options.scene, options.width, options.height});
    n.pass->reflect(n.reflection);
    for (const PortDesc& port : n.reflection.ports()) {
      if (port.direction != PortDirection::Input && port.kind == ResourceKind::Texture &&
          port.format == Format::Unknown) {
        throw Error(p.type + " declares " +
                    (port.direction == PortDirection::Output ? "output" : "internal") + " '" +
                    port.name + "' without a format (a bug in the pass)");
      }
    }
    nodes.push_back(std::move(n));
  }
}

namespace {

std::string sizeText(const PortDesc& p) {
  if (p.fixedWidth) return std::to_string(p.fixedWidth) + "x" + std::to_string(p.fixedHeight);
  std::ostringstream s;
  s << p.scale << "x the frame size";
  return s.str();
}

bool sameSize(const PortDesc& a, const PortDesc& b) {
  if (a.fixedWidth || b.fixedWidth)
    return a.fixedWidth == b.fixedWidth && a.fixedHeight == b.fixedHeight;
  return a.scale == b.scale;
}

}  // namespace

PortDesc Graph::Impl::importPort(const GraphDesc& desc, const std::string& name,
                                 const std::string& path) {
  const GraphDesc::Import* i = desc.findImport(name);
  if (!i) {
    std::string known;
    for (const auto& d : desc.imports) known += (known.empty() ? "" : ", ") + d.name;
    fail(path, "no import named '" + name + "' (" +
                   (known.empty() ? "the graph declares no imports" : "imports are: " + known) +
                   ")");
  }
  PortDesc p;
  p.name = name;
  p.direction = PortDirection::Output;
  p.kind = i->kind;
  p.format = i->format;
  p.scale = i->scale;
  return p;
}

void Graph::Impl::validateEdges(const GraphDesc& desc) {
  std::map<std::string, std::string> fedBy;           // "pass.input" -> path of the edge feeding it
  std::map<std::string, std::string> readImports;     // import -> first edge reading it
  std::map<std::string, std::string> writtenImports;  // import -> the edge writing it
  std::map<std::string, std::string> importWriters;   // "pass.output" -> import it writes
  auto check = [&](const GraphDesc::Edge& e, bool history) {
    bool fromImport = e.fromPass == kImportsPass, toImport = e.toPass == kImportsPass;
    if (fromImport && toImport) fail(e.path, "an edge cannot connect two imports");
    if (history && toImport) {
      fail(e.path, "a history edge cannot write an import; use an edge");
    }
    PortDesc fromImportPort, toImportPort;
    if (fromImport) fromImportPort = importPort(desc, e.fromPort, e.path + "[0]");
    if (toImport) toImportPort = importPort(desc, e.toPort, e.path + "[1]");
    const PortDesc& out = fromImport ? fromImportPort
                                     : port(node(e.fromPass, e.path + "[0]"), e.fromPort,
                                            PortDirection::Output, e.path + "[0]");
    const PortDesc& in = toImport ? toImportPort
                                  : port(node(e.toPass, e.path + "[1]"), e.toPort,
                                         PortDirection::Input, e.path + "[1]");
    std::string a = e.fromPass + "." + e.fromPort, b = e.toPass + "." + e.toPort;
    if (fromImport) {
      readImports.emplace(e.fromPort, e.path);
      auto w = writtenImports.find(e.fromPort);
      if (w != writtenImports.end())
        fail(e.path, "'" + a + "' is written by " + w->second + "; read that pass output instead");
    }
    if (toImport) {
      auto r = readImports.find(e.toPort);
      if (r != readImports.end())
        fail(e.path, "'" + b + "' is read by " + r->second +
                         "; an import is either read by passes or written by one");
      auto [it, inserted] = importWriters.emplace(a, b);
      if (!inserted)
        fail(e.path,
             "'" + a + "' already writes '" + it->second + "' (an output writes one import)");
      writtenImports.emplace(e.toPort, e.path);
      if (in.kind == ResourceKind::Texture && in.format != out.format) {
        fail(e.path, "format mismatch: '" + a + "' is " + std::string(formatName(out.format)) +
                         " but import '" + e.toPort + "' is " + std::string(formatName(in.format)));
      }
    }
    if (out.kind != in.kind) {
      fail(e.path, "'" + a + "' is a " +
                       (out.kind == ResourceKind::Texture ? "texture" : "buffer") + " but '" + b +
                       "' expects a " + (in.kind == ResourceKind::Texture ? "texture" : "buffer"));
    }
    if (in.kind == ResourceKind::Texture && in.format != Format::Unknown &&
        in.format != out.format) {
      fail(e.path, "format mismatch: '" + a + "' is " + std::string(formatName(out.format)) +
                       " but '" + b + "' expects " + std::string(formatName(in.format)));
    }
    if (in.kind == ResourceKind::Texture && in.layers != out.layers) {
      fail(e.path, "layer mismatch: '" + a + "' has " + std::to_string(out.layers) +
                       " array layers but '" + b + "' expects " + std::to_string(in.layers));
    }
    if (in.kind == ResourceKind::Texture && !sameSize(out, in)) {
      fail(e.path, "size mismatch: '" + a + "' is " + sizeText(out) + " but '" + b + "' expects " +
                       sizeText(in));
    }
    // An import's size is the host's, checked when it is bound.
    if (!fromImport && in.kind == ResourceKind::Buffer && (in.bytesPerPixel || in.fixedBytes) &&
        (in.bytesPerPixel != out.bytesPerPixel || in.fixedBytes != out.fixedBytes)) {
      fail(e.path, "size mismatch: buffer '" + a + "' has " + std::to_string(out.bytesPerPixel) +
                       " bytes per pixel + " + std::to_string(out.fixedBytes) + " but '" + b +
                       "' expects " + std::to_string(in.bytesPerPixel) + " + " +
                       std::to_string(in.fixedBytes));
    }
    if (history && fromImport && out.kind == ResourceKind::Buffer) {
      fail(e.path, "a history edge from an import carries a texture; '" + a + "' is a buffer");
    }
    auto [it, inserted] = fedBy.emplace(b, e.path);
    if (!inserted)
      fail(e.path,
           "input '" + b + "' is already fed by " + it->second + " (an input takes one edge)");
  };
  for (const auto& e : desc.edges) check(e, false);
  for (const auto& e : desc.history) check(e, true);
  for (const auto& e : desc.history) {
    auto w = importWriters.find(e.fromPass + "." + e.fromPort);
    if (w != importWriters.end())
      fail(e.path, "'" + w->first + "' writes '" + w->second +
                       "', so it cannot also be read through a history edge");
  }
  for (const auto& o : desc.outputs) {
    Node& n = node(o.pass, o.path);
    const PortDesc* p = n.reflection.find(o.port);
    if (!p || p->direction == PortDirection::Input) {
      std::string known;
      for (const PortDesc& d : n.reflection.ports()) {
        if (d.direction != PortDirection::Input) known += (known.empty() ? "" : ", ") + d.name;
      }
      fail(o.path, "pass '" + o.pass + "' (" + n.desc.type + ") has no output '" + o.port +
                       "' (its outputs: " + known + ")");
    }
  }
}

void Graph::Impl::cull(const GraphDesc& desc) {
  std::vector<size_t> work;
  auto index = [&](const std::string& name) {
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (nodes[i].desc.name == name) return i;
    }
    return size_t(0);
  };
  for (const auto& o : desc.outputs) work.push_back(index(o.pass));
  // A pass that writes into a host resource is needed like a marked output.
  for (const auto& e : desc.edges) {
    if (e.toPass == kImportsPass) work.push_back(index(e.fromPass));
  }
  if (work.empty()) fail("outputs", "the graph marks no outputs and writes no imports");
  while (!work.empty()) {
    size_t i = work.back();
    work.pop_back();
    if (nodes[i].alive) continue;
    nodes[i].alive = true;
    // A history edge makes its producer needed too: the consumer reads its last value.
    for (const auto* list : {&desc.edges, &desc.history}) {
      for (const auto& e : *list) {
        if (e.toPass != nodes[i].desc.name || e.fromPass == kImportsPass) continue;
        const PortDesc* port = nodes[i].reflection.find(e.toPort);
        if (port && port->ignored) continue;
        work.push_back(index(e.fromPass));
      }
    }
  }
  for (Node& n : nodes) {
    if (!n.alive) continue;
    for (const PortDesc& p : n.reflection.ports()) {
      if (p.direction != PortDirection::Input || p.optional || p.ignored) continue;
      bool connected = false;
      for (const auto* list : {&desc.edges, &desc.history}) {
        for (const auto& e : *list)
          connected = connected || (e.toPass == n.desc.name && e.toPort == p.name);
      }
      if (!connected) {
        fail(n.desc.path, "required input '" + p.name +
                              "' is not connected (expected an edge [\"<pass>.<output>\", \"" +
                              n.desc.name + "." + p.name + "\"] in edges or history)");
      }
    }
  }
}

void Graph::Impl::sort(const GraphDesc& desc) {
  std::map<std::string, size_t> indexOf;
  for (size_t i = 0; i < nodes.size(); ++i) indexOf[nodes[i].desc.name] = i;
  std::vector<std::vector<std::pair<size_t, std::string>>> next(nodes.size());
  std::vector<int> indegree(nodes.size(), 0);
  for (const auto& e : desc.edges) {
    if (e.fromPass == kImportsPass || e.toPass == kImportsPass) continue;
    size_t a = indexOf[e.fromPass], b = indexOf[e.toPass];
    if (!nodes[a].alive || !nodes[b].alive) continue;
    next[a].push_back({b, e.path});
    ++indegree[b];
  }
  // Kahn's algorithm, ties broken by declaration order so the order is stable and readable.
  std::vector<bool> done(nodes.size(), false);
  while (true) {
    int pick = -1;
    for (size_t i = 0; i < nodes.size() && pick < 0; ++i) {
      if (nodes[i].alive && !done[i] && indegree[i] == 0) pick = int(i);
    }
    if (pick < 0) break;
    done[size_t(pick)] = true;
    nodes[size_t(pick)].order = int(order.size());
    order.push_back(size_t(pick));
    for (auto& [b, path] : next[size_t(pick)]) --indegree[b];
  }
  size_t alive =
      size_t(std::count_if(nodes.begin(), nodes.end(), [](const Node& n) { return n.alive; }));
  if (order.size() == alive) return;

  // Walk forward from any node left over until a node repeats: that is the cycle.
  size_t start = 0;
  while (!nodes[start].alive || done[start]) ++start;
  std::vector<size_t> path{start};
  std::vector<std::string> edgePaths;
  std::map<size_t, size_t> seenAt{{start, 0}};
  while (true) {
    size_t cur = path.back();
    auto it = std::find_if(next[cur].begin(), next[cur].end(),
                           [&](const auto& p) { return !done[p.first]; });
    path.push_back(it->first);
    edgePaths.push_back(it->second);
    auto seen = seenAt.find(it->first);
    if (seen != seenAt.end()) {
      std::string names, edges;
      for (size_t i = seen->second; i < path.size(); ++i) {
        names += (names.empty() ? "" : " -> ") + nodes[path[i]].desc.name;
      }
      for (size_t i = seen->second; i < edgePaths.size(); ++i) {
        edges += (edges.empty() ? "" : ", ") + edgePaths[i];
      }
      fail("edges", "cycle " + names + " (" + edges +
                        "); to read a value from the previous frame, put that edge in \"history\"");
    }
    seenAt[it->first] = path.size() - 1;
  }
}

}  // namespace guidegraph
