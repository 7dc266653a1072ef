// Parsing graph JSON into a GraphDesc. Structure only: pass types and ports are checked when
// the graph is compiled against a registry.
#include "guidegraph/graph_desc.h"

#include <algorithm>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "guidegraph/error.h"
#include "json_text.h"

namespace guidegraph {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& path, const std::string& what) {
  throw Error(file + ": " + (path.empty() ? "(top level)" : path) + ": " + what);
}

std::string describe(const Json& value) {
  if (value.is_null()) return "null";
  if (value.is_boolean()) return "a boolean";
  if (value.is_number()) return "a number";
  if (value.is_string()) return "a string";
  if (value.is_array()) return "an array";
  return "an object";
}

bool isIdentifier(const std::string& s) {
  static const std::regex pattern("[A-Za-z_][A-Za-z0-9_]*");
  return std::regex_match(s, pattern);
}

void checkFields(const std::string& file, const std::string& path, const Json& object,
                 std::initializer_list<const char*> allowed) {
  for (const auto& [key, value] : object.items()) {
    bool ok = false;
    std::string list;
    for (const char* a : allowed) {
      ok = ok || key == a;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    if (!ok)
      fail(file, path.empty() ? key : path + "." + key,
           "unknown field (expected one of " + list + ")");
  }
}

// "pass.port" -> {pass, port}
std::pair<std::string, std::string> splitEndpoint(const std::string& file, const std::string& path,
                                                  const Json& value) {
  if (!value.is_string())
    fail(file, path, "expected a string \"pass.port\", got " + describe(value));
  std::string s = value.get<std::string>();
  size_t dot = s.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == s.size() ||
      s.find('.', dot + 1) != std::string::npos) {
    fail(file, path, "expected \"pass.port\", got \"" + s + "\"");
  }
  return {s.substr(0, dot), s.substr(dot + 1)};
}

std::vector<GraphDesc::Edge> parseEdges(const std::string& file, const Json& root,
                                        const char* key) {
  std::vector<GraphDesc::Edge> edges;
  if (!root.contains(key)) return edges;
  const Json& list = root[key];
  if (!list.is_array())
    fail(file, key,
         "expected an array of [\"pass.output\", \"pass.input\"] pairs, got " + describe(list));
  for (size_t i = 0; i < list.size(); ++i) {
    std::string path = std::string(key) + "[" + std::to_string(i) + "]";
    const Json& e = list[i];
    if (!e.is_array() || e.size() != 2) {
      fail(file, path,
           "expected a pair [\"pass.output\", \"pass.input\"], got " + describe(e) +
               (e.is_array() ? " of " + std::to_string(e.size()) + " items" : ""));
    }
    GraphDesc::Edge edge;
    std::tie(edge.fromPass, edge.fromPort) = splitEndpoint(file, path + "[0]", e[0]);
    std::tie(edge.toPass, edge.toPort) = splitEndpoint(file, path + "[1]", e[1]);
    edge.path = path;
    edges.push_back(edge);
  }
  return edges;
}

}  // namespace

GraphDesc GraphDesc::parse(const std::string& text, const std::string& file) {
  // Nesting, duplicate keys (nlohmann would keep the last silently), syntax and number range
  // are checked there; every error names the file and the line, column or JSON path.
  Json root = detail::parseStrictJson<Json>(text, file);
  if (!root.is_object()) fail(file, "", "expected a JSON object, got " + describe(root));
  checkFields(
      file, "", root,
      {"$schema", "name", "description", "passes", "imports", "edges", "history", "outputs"});
  // "$schema" points editors at docs/schema/graph.schema.json; the runtime only checks its type.
  if (root.contains("$schema") && !root["$schema"].is_string())
    fail(file, "$schema",
         "expected a string (the path or URL of a JSON Schema), got " + describe(root["$schema"]));

  GraphDesc desc;
  desc.file = file;
  if (root.contains("name")) {
    if (!root["name"].is_string())
      fail(file, "name", "expected a string, got " + describe(root["name"]));
    desc.name = root["name"].get<std::string>();
  }
  if (!root.contains("passes"))
    fail(file, "passes", "missing (expected an object of named passes)");
  const Json& passes = root["passes"];
  if (!passes.is_object() || passes.empty()) {
    fail(file, "passes", "expected a non-empty object of named passes, got " + describe(passes));
  }
  for (const auto& [name, value] : passes.items()) {
    std::string path = "passes." + name;
    if (!isIdentifier(name))
      fail(file, path, "pass names must be identifiers ([A-Za-z_][A-Za-z0-9_]*)");
    if (name == kImportsPass)
      fail(file, path, "'imports' is reserved: edges name imported resources \"imports.<name>\"");
    if (!value.is_object())
      fail(file, path, "expected an object with \"type\", got " + describe(value));
    checkFields(file, path, value, {"type", "params"});
    if (!value.contains("type")) fail(file, path + ".type", "missing (expected a pass type name)");
    if (!value["type"].is_string())
      fail(file, path + ".type", "expected a string, got " + describe(value["type"]));
    Pass pass;
    pass.name = name;
    pass.type = value["type"].get<std::string>();
    pass.path = path;
    if (value.contains("params")) {
      if (!value["params"].is_object()) {
        fail(file, path + ".params", "expected an object, got " + describe(value["params"]));
      }
      pass.params = value["params"];
    }
    desc.passes.push_back(std::move(pass));
  }
  if (root.contains("imports")) {
    const Json& imports = root["imports"];
    if (!imports.is_object()) {
      fail(file, "imports", "expected an object of named imports, got " + describe(imports));
    }
    for (const auto& [name, value] : imports.items()) {
      std::string path = "imports." + name;
      if (!isIdentifier(name))
        fail(file, path, "import names must be identifiers ([A-Za-z_][A-Za-z0-9_]*)");
      if (!value.is_object())
        fail(file, path, "expected an object with \"format\" or \"kind\", got " + describe(value));
      checkFields(file, path, value, {"kind", "format", "scale", "description"});
      Import import;
      import.name = name;
      import.path = path;
      if (value.contains("kind")) {
        const Json& kind = value["kind"];
        if (!kind.is_string() || (kind != "texture" && kind != "buffer"))
          fail(file, path + ".kind",
               "expected \"texture\" or \"buffer\", got " +
                   (kind.is_string() ? "\"" + kind.get<std::string>() + "\"" : describe(kind)));
        if (kind == "buffer") import.kind = ResourceKind::Buffer;
      }
      if (import.kind == ResourceKind::Buffer) {
        for (const char* key : {"format", "scale"}) {
          if (value.contains(key))
            fail(file, path + "." + key, "a buffer import has no " + std::string(key));
        }
      } else {
        if (!value.contains("format"))
          fail(file, path + ".format",
               "missing (a texture import needs a format, e.g. \"rgba32f\")");
        const Json& format = value["format"];
        std::optional<Format> parsed;
        if (format.is_string()) parsed = parseFormat(format.get<std::string>());
        if (!parsed || *parsed == Format::Unknown) {
          fail(file, path + ".format",
               "expected a format name (rgba32f, rgba16f, rg32f, rg16f, r32f, r16f, rgba8, r32ui, "
               "rg32ui, rgba32ui, d32f), got " +
                   (format.is_string() ? "\"" + format.get<std::string>() + "\""
                                       : describe(format)));
        }
        import.format = *parsed;
        if (value.contains("scale")) {
          const Json& scale = value["scale"];
          if (!scale.is_number() || !(scale.get<double>() > 0.0) || scale.get<double>() > 16.0)
            fail(file, path + ".scale", "expected a number in (0, 16], got " + scale.dump());
          import.scale = scale.get<float>();
        }
      }
      desc.imports.push_back(std::move(import));
    }
  }
  desc.edges = parseEdges(file, root, "edges");
  desc.history = parseEdges(file, root, "history");

  bool writesImport = std::any_of(desc.edges.begin(), desc.edges.end(),
                                  [](const Edge& e) { return e.toPass == kImportsPass; });
  if (!root.contains("outputs") && writesImport) return desc;
  if (!root.contains("outputs"))
    fail(file, "outputs", "missing (expected an array of \"pass.output\")");
  const Json& outputs = root["outputs"];
  if (!outputs.is_array() || outputs.empty()) {
    fail(file, "outputs",
         "expected a non-empty array of \"pass.output\", got " + describe(outputs));
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < outputs.size(); ++i) {
    std::string path = "outputs[" + std::to_string(i) + "]";
    auto [pass, port] = splitEndpoint(file, path, outputs[i]);
    if (!seen.insert(pass + "." + port).second)
      fail(file, path, "duplicate output \"" + pass + "." + port + "\"");
    desc.outputs.push_back({pass, port, path});
  }
  return desc;
}

const GraphDesc::Import* GraphDesc::findImport(const std::string& name) const {
  for (const Import& i : imports) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

void GraphDesc::addImport(const Import& import) {
  std::string where = (file.empty() ? "<graph>" : file) + ": imports." + import.name + ": ";
  if (!isIdentifier(import.name))
    throw Error(where + "import names must be identifiers ([A-Za-z_][A-Za-z0-9_]*)");
  if (findImport(import.name)) throw Error(where + "duplicate name (each import is declared once)");
  if (import.kind == ResourceKind::Texture && import.format == Format::Unknown)
    throw Error(where + "a texture import needs a format");
  Import copy = import;
  copy.path = "imports." + import.name;
  imports.push_back(std::move(copy));
}

void GraphDesc::addPass(const std::string& name, const std::string& type, Json params) {
  std::string where = file.empty() ? "<graph>" : file;
  std::string path = "passes." + name;
  if (!isIdentifier(name))
    fail(where, path, "pass names must be identifiers ([A-Za-z_][A-Za-z0-9_]*)");
  if (name == kImportsPass)
    fail(where, path, "'imports' is reserved: edges name imported resources \"imports.<name>\"");
  if (findPass(name)) fail(where, path, "duplicate pass name (each pass is declared once)");
  if (type.empty()) fail(where, path + ".type", "missing (expected a pass type name)");
  if (!params.is_object())
    fail(where, path + ".params", "expected an object, got " + describe(params));
  passes.push_back({name, type, std::move(params), path});
}

const GraphDesc::Pass* GraphDesc::findPass(const std::string& name) const {
  for (const Pass& p : passes) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

namespace {

GraphDesc::Edge makeEdge(const std::string& file, const std::string& path, const std::string& from,
                         const std::string& to) {
  std::string where = file.empty() ? "<graph>" : file;
  GraphDesc::Edge edge;
  std::tie(edge.fromPass, edge.fromPort) = splitEndpoint(where, path + "[0]", Json(from));
  std::tie(edge.toPass, edge.toPort) = splitEndpoint(where, path + "[1]", Json(to));
  edge.path = path;
  return edge;
}

}  // namespace

void GraphDesc::addEdge(const std::string& from, const std::string& to) {
  edges.push_back(makeEdge(file, "edges[" + std::to_string(edges.size()) + "]", from, to));
}

void GraphDesc::addHistoryEdge(const std::string& from, const std::string& to) {
  history.push_back(makeEdge(file, "history[" + std::to_string(history.size()) + "]", from, to));
}

void GraphDesc::markOutput(const std::string& resource) {
  std::string path = "outputs[" + std::to_string(outputs.size()) + "]";
  auto [pass, port] = splitEndpoint(file.empty() ? "<graph>" : file, path, Json(resource));
  for (const Output& o : outputs) {
    if (o.pass == pass && o.port == port) return;
  }
  outputs.push_back({pass, port, path});
}

void GraphDesc::replacePassWithImports(const std::string& pass,
                                       const std::vector<std::pair<std::string, Format>>& ports) {
  std::string name = file.empty() ? "<graph>" : file;
  auto it =
      std::find_if(passes.begin(), passes.end(), [&](const Pass& p) { return p.name == pass; });
  if (it == passes.end()) {
    std::string known;
    for (const Pass& p : passes) known += (known.empty() ? "" : ", ") + p.name;
    throw Error(name + ": cannot replace pass '" + pass + "': no such pass (passes are: " + known +
                ")");
  }
  std::string listed;
  for (const auto& [port, format] : ports) listed += (listed.empty() ? "" : ", ") + port;
  auto reroute = [&](std::vector<Edge>& list) {
    std::vector<Edge> kept;
    for (const Edge& e : list) {
      if (e.toPass == pass) continue;  // its inputs go with it
      if (e.fromPass != pass) {
        kept.push_back(e);
        continue;
      }
      auto port = std::find_if(ports.begin(), ports.end(),
                               [&](const auto& p) { return p.first == e.fromPort; });
      if (port == ports.end()) {
        throw Error(name + ": " + e.path + ": '" + pass + "." + e.fromPort + "' feeds '" +
                    e.toPass + "." + e.toPort + "' but is not among the imports replacing '" +
                    pass + "' (given: " + (listed.empty() ? "none" : listed) + ")");
      }
      Edge replaced = e;
      replaced.fromPass = kImportsPass;
      kept.push_back(replaced);
    }
    list = std::move(kept);
  };
  reroute(edges);
  reroute(history);  // the graph keeps a copy of the host's previous frame for these
  for (const auto& [port, format] : ports) {
    if (!findImport(port)) addImport({port, ResourceKind::Texture, format, 1.0f, ""});
  }
  std::erase_if(outputs, [&](const Output& o) { return o.pass == pass; });
  passes.erase(it);
}

GraphDesc GraphDesc::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot open graph file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), file.string());
}

void GraphDesc::setParam(const std::string& pass, const std::string& param, const Json& value) {
  for (Pass& p : passes) {
    if (p.name == pass) {
      p.params[param] = value;
      return;
    }
  }
  std::string known;
  for (const Pass& p : passes) known += (known.empty() ? "" : ", ") + p.name;
  throw Error(file + ": --param " + pass + "." + param + ": no pass named '" + pass +
              "' (passes are: " + known + ")");
}

}  // namespace guidegraph
