// A graph description: the graph file's passes, edges, history edges, outputs and imports as
// parsed and structurally checked (docs/graph-format.md), before any pass or device exists.
// No Vulkan here: tools that read, write or check graph files need only this header.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "guidegraph/format.h"
#include "guidegraph/params.h"

namespace guidegraph {

// The graph as written in JSON (docs/graph-format.md), with the JSON path of every item so
// errors can point at it.
struct GraphDesc {
  struct Pass {
    std::string name;
    std::string type;
    Json params = Json::object();
    std::string path;  // "passes.trace"
  };
  struct Edge {
    std::string fromPass, fromPort, toPass, toPort;
    std::string path;  // "edges[3]"
  };
  std::string file;  // for messages
  std::string name;
  std::vector<Pass> passes;
  std::vector<Edge> edges;
  std::vector<Edge> history;
  struct Output {
    std::string pass, port;
    std::string path;
  };
  std::vector<Output> outputs;
  // Resources the host owns and binds with Graph::bindImport (docs/embedding.md). Edges name
  // them "imports.<name>": an edge from an import feeds a pass input with the host's
  // resource; an edge to an import makes a pass output write straight into it. A history edge
  // from a texture import reads the host's previous frame, which the graph copies each frame.
  struct Import {
    std::string name;
    ResourceKind kind = ResourceKind::Texture;
    Format format = Format::Unknown;  // textures: required
    float scale = 1.0f;               // textures: the size is scale x the frame size
    std::string path;                 // "imports.posW"
  };
  std::vector<Import> imports;

  // Parses and checks the structure (not pass types); throws with file and JSON path.
  static GraphDesc parse(const std::string& text, const std::string& file);
  static GraphDesc load(const std::filesystem::path& file);
  // Overrides "pass.param=value" (validated against the schema when the graph is compiled).
  void setParam(const std::string& pass, const std::string& param, const Json& value);

  const Import* findImport(const std::string& name) const;
  // Declares an import (a name is an identifier, used once); throws guidegraph::Error.
  void addImport(const Import& import);
  // Building a graph in code (a bench appending measurement passes to a loaded graph). Each
  // throws guidegraph::Error naming the file and the JSON path the item would have.
  // Appends a pass: `name` an identifier not yet used (nor "imports"), `params` an object
  // (checked against the type's schema when the graph is built).
  void addPass(const std::string& name, const std::string& type, Json params = Json::object());
  const Pass* findPass(const std::string& name) const;
  // Appends the edge ["from", "to"] ("pass.port" or "imports.name" endpoints).
  void addEdge(const std::string& from, const std::string& to);
  // Appends the history edge ["from", "to"]: `to` reads last frame's `from`.
  void addHistoryEdge(const std::string& from, const std::string& to);
  // Marks "pass.port" as a graph output; marking it again changes nothing.
  void markOutput(const std::string& resource);
  // Removes `pass` and its edges. Each edge or history edge that read `pass.<port>` for a
  // listed port reads the texture import "<port>" (declared here with the given format)
  // instead; an edge reading any other output of the pass is an error. Outputs that name the
  // pass are dropped. For hosts that bring their own G-buffer (docs/embedding.md).
  void replacePassWithImports(const std::string& pass,
                              const std::vector<std::pair<std::string, Format>>& ports);
};

// The pseudo pass name of imports in edge endpoints; no pass may take it.
inline constexpr const char* kImportsPass = "imports";

}  // namespace guidegraph
