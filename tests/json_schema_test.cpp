// The JSON Schemas of graph files and scene descriptions (docs/schema/): generated from the
// pass registry and the scene reader, kept in sync, and checked with an independent validator
// (jsonschema in .venv) against every shipped file and against broken ones.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "test_common.h"

namespace guidegraph::test {
namespace {

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::filesystem::path schemaFile(const std::string& kind) {
  return sourceDir() / "docs" / "schema" / (kind + ".schema.json");
}

// Runs the validator on `files`; returns its exit status and its report in `report`.
int validate(const std::string& kind, const std::vector<std::filesystem::path>& files,
             std::string* report) {
  std::string command = "'" + (sourceDir() / ".venv" / "bin" / "python").string() + "' '" +
                        (sourceDir() / "tests" / "validate_json_schema.py").string() + "' '" +
                        schemaFile(kind).string() + "'";
  for (const auto& f : files) command += " '" + f.string() + "'";
  command += " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  report->clear();
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) report->append(buffer, n);
  return ::pclose(pipe);
}

std::vector<std::filesystem::path> shippedFiles(const std::filesystem::path& folder,
                                                const std::string& suffix) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    const std::string name = e.path().filename().string();
    if (name.size() > suffix.size() && name.ends_with(suffix)) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

class JsonSchema : public GraphTest {
 protected:
  void SetUp() override {
    GraphTest::SetUp();
    if (!std::filesystem::exists(sourceDir() / ".venv" / "bin" / "python"))
      GTEST_FAIL() << "the project's .venv is missing: run scripts/setup-python.sh";
  }
  // Writes `text` to a temporary file named `name` and returns its path.
  std::filesystem::path write(const std::string& name, const std::string& text) {
    std::filesystem::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path dir_ = tempDir("json-schema");
};

TEST(JsonSchemaDocs, GraphSchemaIsInSync) {
  PassRegistry registry;
  registerAllPasses(registry);
  EXPECT_EQ(Json::parse(readText(schemaFile("graph"))), graphJsonSchema(registry))
      << "docs/schema/graph.schema.json is stale: run build/bin/guidegraph passes --json-schema "
         "graph > docs/schema/graph.schema.json";
}

TEST(JsonSchemaDocs, SceneSchemaIsInSync) {
  EXPECT_EQ(nlohmann::ordered_json::parse(readText(schemaFile("scene"))),
            sceneDescriptionJsonSchema())
      << "docs/schema/scene.schema.json is stale: run build/bin/guidegraph passes --json-schema "
         "scene > docs/schema/scene.schema.json";
}

TEST_F(JsonSchema, ValidatesEveryShippedGraphAndSceneDescription) {
  std::vector<std::filesystem::path> graphs = shippedFiles(sourceDir() / "graphs", ".json");
  std::vector<std::filesystem::path> scenes =
      shippedFiles(sourceDir() / "samples" / "scenes", ".scene.json");
  ASSERT_GE(graphs.size(), 8u);
  ASSERT_GE(scenes.size(), 7u);
  for (const auto& f : graphs) EXPECT_NE(readText(f).find("\"$schema\""), std::string::npos) << f;
  for (const auto& f : scenes) EXPECT_NE(readText(f).find("\"$schema\""), std::string::npos) << f;
  std::string report;
  EXPECT_EQ(validate("graph", graphs, &report), 0) << report;
  EXPECT_EQ(validate("scene", scenes, &report), 0) << report;
}

TEST_F(JsonSchema, RejectsBrokenGraphsAsTheRuntimeDoes) {
  // A complete graph, then variants broken in one place each: the schema and the runtime
  // (parse + compile) must both accept the first and both reject every variant.
  auto graph = [](const std::string& tonemap, const std::string& rest = "") {
    return R"({ "$schema": "x", "passes": { "s": { "type": "TestPattern" }, "tonemap": { "type": "ToneMap")" +
           tonemap + R"( } }, "edges": [["s.color", "tonemap.input"]])" +
           (rest.empty() ? R"(, "outputs": ["tonemap.output"])" : rest) + " }";
  };
  const std::string valid = graph(R"(, "params": { "exposure": 1, "operator": "hable" })");
  std::string report;
  EXPECT_EQ(validate("graph", {write("valid.json", valid)}, &report), 0) << report;
  EXPECT_EQ(compileError(valid), "");

  const std::vector<std::pair<std::string, std::string>> broken = {
      {"unknown-param.json", graph(R"(, "params": { "exposur": 1 })")},
      {"out-of-range.json", graph(R"(, "params": { "exposure": 30 })")},
      {"bad-choice.json", graph(R"(, "params": { "operator": "filmic" })")},
      {"bool-as-int.json", graph(R"(, "params": { "srgb": 1 })")},
      {"int-not-integral.json",
       R"({ "passes": { "a": { "type": "Accumulate", "params": { "maxFrames": 2.5 } },
          "s": { "type": "TestPattern" } }, "edges": [["s.color", "a.input"]], "outputs": ["a.output"] })"},
      {"unknown-field.json", graph(R"(, "param": {})")},
      {"bad-endpoint.json", graph("", R"(, "outputs": ["tonemap"])")},
      {"edge-triple.json",
       graph("", R"(, "history": [["a.b", "c.d", "e.f"]], "outputs": ["tonemap.output"])")},
      {"top-level-typo.json", graph("", R"(, "output": ["tonemap.output"])")},
      {"bad-pass-name.json",
       R"({ "passes": { "my-pass": { "type": "TestPattern" } }, "outputs": ["my-pass.color"] })"},
  };
  for (const auto& [name, text] : broken) {
    EXPECT_NE(validate("graph", {write(name, text)}, &report), 0)
        << name << " passed the schema: " << report;
    EXPECT_NE(compileError(text, name), "") << name << " passed the runtime";
  }
}

TEST_F(JsonSchema, RejectsBrokenSceneDescriptions) {
  const std::vector<std::pair<std::string, std::string>> broken = {
      {"no-gltf.scene.json", R"({ "description": "x" })"},
      {"typo.scene.json", R"({ "gltf": "a.gltf", "sunn": {} })"},
      {"roughness.scene.json",
       R"({ "gltf": "a.gltf", "materialOverrides": [{ "name": "*", "roughness": 2 }] })"},
      {"name-and-index.scene.json",
       R"({ "gltf": "a.gltf", "materialOverrides": [{ "name": "*", "index": 0 }] })"},
      {"sun-without-radiance.scene.json",
       R"({ "gltf": "a.gltf", "sun": { "direction": [0, 1, 0] } })"},
      {"camera-vec2.scene.json",
       R"({ "gltf": "a.gltf", "camera": { "position": [0, 1], "target": [0, 0, 0] } })"},
  };
  for (const auto& [name, text] : broken) {
    std::string report;
    EXPECT_NE(validate("scene", {write(name, text)}, &report), 0)
        << name << " passed the schema: " << report;
  }
}

TEST(JsonSchemaField, ParsersAcceptAStringSchemaAndRejectOtherTypes) {
  const std::string graph = R"({ "$schema": "../docs/schema/graph.schema.json",
      "passes": { "s": { "type": "TestPattern" } }, "outputs": ["s.color"] })";
  EXPECT_NO_THROW(GraphDesc::parse(graph, "g.json"));
  try {
    GraphDesc::parse(R"({ "$schema": 1, "passes": { "s": { "type": "TestPattern" } },
                          "outputs": ["s.color"] })",
                     "g.json");
    FAIL() << "a numeric $schema was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("g.json: $schema: expected a string"));
  }
}

}  // namespace
}  // namespace guidegraph::test
