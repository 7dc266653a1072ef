// Every class of bad graph gets an error naming the file, the JSON path and what was expected.
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

class GraphErrors : public GraphTest {};

// A valid two-pass graph to mutate.
const char* kValid = R"({
  "passes": {
    "a": { "type": "Const", "params": { "value": 2.0 } },
    "b": { "type": "Add" }
  },
  "edges": [ ["a.out", "b.a"] ],
  "outputs": ["b.out"]
})";

TEST_F(GraphErrors, ValidGraphCompiles) {
  EXPECT_EQ(compileError(kValid), "");
}

TEST_F(GraphErrors, SyntaxErrorGivesLineAndColumn) {
  std::string e =
      compileError("{\n  \"passes\": {\n    \"a\": { \"type\": \"Const\" },,\n  }\n}", "bad.json");
  EXPECT_THAT(e, HasSubstr("bad.json:3:"));
  EXPECT_THAT(e, HasSubstr("JSON syntax error"));
}

TEST_F(GraphErrors, TopLevelMustBeObject) {
  EXPECT_THAT(compileError("[1, 2]", "g.json"),
              HasSubstr("g.json: (top level): expected a JSON object, got an array"));
}

TEST_F(GraphErrors, UnknownTopLevelField) {
  EXPECT_THAT(
      compileError(R"({"passes": {"a": {"type": "Const"}}, "outputs": ["a.out"], "egdes": []})"),
      HasSubstr("test.json: egdes: unknown field (expected one of $schema, name, description, passes, "
                "imports, edges, history, outputs)"));
}

TEST_F(GraphErrors, UnknownPassType) {
  std::string e =
      compileError(R"({"passes": {"a": {"type": "NoSuchPass"}}, "outputs": ["a.out"]})");
  EXPECT_THAT(e,
              HasSubstr("test.json: passes.a.type: unknown pass type 'NoSuchPass' (registered: "));
  EXPECT_THAT(e, HasSubstr("ToneMap"));
}

TEST_F(GraphErrors, MissingType) {
  EXPECT_THAT(compileError(R"({"passes": {"a": {"params": {}}}, "outputs": ["a.out"]})"),
              HasSubstr("test.json: passes.a.type: missing (expected a pass type name)"));
}

TEST_F(GraphErrors, UnknownOutputPort) {
  std::string json = kValid;
  json.replace(json.find("\"a.out\""), 7, "\"a.color\"");
  EXPECT_THAT(
      compileError(json),
      HasSubstr(
          "test.json: edges[0][0]: pass 'a' (Const) has no output 'color' (its outputs: out)"));
}

TEST_F(GraphErrors, UnknownInputPort) {
  std::string json = kValid;
  json.replace(json.find("\"b.a\""), 5, "\"b.x\"");
  EXPECT_THAT(
      compileError(json),
      HasSubstr("test.json: edges[0][1]: pass 'b' (Add) has no input 'x' (its inputs: a, b)"));
}

TEST_F(GraphErrors, EdgeFromAnInput) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"a": {"type": "Const"}, "b": {"type": "Add"}, "c": {"type": "Add"}},
      "edges": [["a.out", "b.a"], ["b.a", "c.a"]], "outputs": ["c.out"]})"),
      HasSubstr("edges[1][0]: 'b.a' is an input; expected an output here"));
}

TEST_F(GraphErrors, UnknownPassInEdge) {
  std::string json = kValid;
  json.replace(json.find("\"b.a\""), 5, "\"q.a\"");
  EXPECT_THAT(compileError(json),
              HasSubstr("test.json: edges[0][1]: no pass named 'q' (passes are: a, b)"));
}

TEST_F(GraphErrors, MalformedEndpoint) {
  std::string json = kValid;
  json.replace(json.find("\"b.a\""), 5, "\"b\"");
  EXPECT_THAT(compileError(json),
              HasSubstr("test.json: edges[0][1]: expected \"pass.port\", got \"b\""));
}

TEST_F(GraphErrors, DuplicatePassName) {
  std::string e = compileError(
      R"({"passes": {"a": {"type": "Const"}, "a": {"type": "Add"}}, "outputs": ["a.out"]})");
  EXPECT_THAT(e, HasSubstr("test.json: passes.a: duplicate name"));
}

TEST_F(GraphErrors, InputFedTwice) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"a": {"type": "Const"}, "c": {"type": "Const"}, "b": {"type": "Add"}},
      "edges": [["a.out", "b.a"], ["c.out", "b.a"]], "outputs": ["b.out"]})"),
      HasSubstr("test.json: edges[1]: input 'b.a' is already fed by edges[0]"));
}

TEST_F(GraphErrors, DuplicateOutput) {
  EXPECT_THAT(
      compileError(R"({"passes": {"a": {"type": "Const"}}, "outputs": ["a.out", "a.out"]})"),
      HasSubstr("test.json: outputs[1]: duplicate output \"a.out\""));
}

TEST_F(GraphErrors, FormatMismatch) {
  EXPECT_THAT(
      compileError(R"({"passes": {"a": {"type": "Const"}, "s": {"type": "Sink"}},
      "edges": [["a.out", "s.in"]], "outputs": ["s.out"]})"),
      HasSubstr(
          "test.json: edges[0]: format mismatch: 'a.out' is rgba32f but 's.in' expects rgba16f"));
}

TEST_F(GraphErrors, SizeMismatch) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"a": {"type": "Const", "params": {"half": true}}, "b": {"type": "Add"}},
      "edges": [["a.out", "b.a"]], "outputs": ["b.out"]})"),
      HasSubstr("test.json: edges[0]: size mismatch: 'a.out' is 0.5x the frame size but 'b.a' "
                "expects 1x the frame size"));
}

TEST_F(GraphErrors, BufferIntoTexture) {
  EXPECT_THAT(compileError(R"({"passes": {"a": {"type": "BufferSource"}, "b": {"type": "Add"}},
      "edges": [["a.data", "b.a"]], "outputs": ["b.out"]})"),
              HasSubstr("edges[0]: 'a.data' is a buffer but 'b.a' expects a texture"));
}

TEST_F(GraphErrors, RequiredInputUnconnected) {
  EXPECT_THAT(compileError(R"({"passes": {"b": {"type": "Add"}}, "outputs": ["b.out"]})"),
              HasSubstr("test.json: passes.b: required input 'a' is not connected"));
}

TEST_F(GraphErrors, OptionalInputMayStayUnconnected) {
  EXPECT_EQ(compileError(kValid), "");  // b.b is optional and unconnected in kValid
}

TEST_F(GraphErrors, Cycle) {
  std::string e = compileError(
      R"({"passes": {"a": {"type": "Const"}, "b": {"type": "Add"}, "c": {"type": "Add"}},
      "edges": [["a.out", "b.a"], ["b.out", "c.a"], ["c.out", "b.b"]], "outputs": ["c.out"]})");
  EXPECT_THAT(e, HasSubstr("test.json: edges: cycle b -> c -> b (edges[1], edges[2])"));
  EXPECT_THAT(e, HasSubstr("\"history\""));
}

TEST_F(GraphErrors, HistoryEdgeBreaksCycle) {
  EXPECT_EQ(compileError(
                R"({"passes": {"a": {"type": "Const"}, "b": {"type": "Add"}, "c": {"type": "Add"}},
      "edges": [["a.out", "b.a"], ["b.out", "c.a"]], "history": [["c.out", "b.b"]], "outputs": ["c.out"]})"),
            "");
}

TEST_F(GraphErrors, ParamWrongType) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"t": {"type": "TestPattern", "params": {"intensity": "bright"}}}, "outputs": ["t.color"]})"),
      HasSubstr("test.json: passes.t.params.intensity: expected a number in [0, 1000000], got "
                "\"bright\""));
}

TEST_F(GraphErrors, ParamOutOfRange) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"t": {"type": "TestPattern", "params": {"amplitude": -1}}}, "outputs": ["t.color"]})"),
      HasSubstr("test.json: passes.t.params.amplitude: expected a number in [0, 1000000], got -1"));
}

TEST_F(GraphErrors, ParamBadChoice) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"t": {"type": "TestPattern", "params": {"pattern": "stripes"}}}, "outputs": ["t.color"]})"),
      HasSubstr("passes.t.params.pattern: expected one of \"gradient\", \"noise\", \"checker\", "
                "got \"stripes\""));
}

TEST_F(GraphErrors, UnknownParam) {
  EXPECT_THAT(
      compileError(
          R"({"passes": {"t": {"type": "TestPattern", "params": {"colour": 1}}}, "outputs": ["t.color"]})"),
      HasSubstr("passes.t.params.colour: unknown parameter (expected one of: pattern, amplitude, "
                "intensity)"));
}

TEST_F(GraphErrors, UnknownOutput) {
  EXPECT_THAT(compileError(R"({"passes": {"t": {"type": "TestPattern"}}, "outputs": ["t.image"]})"),
              HasSubstr("test.json: outputs[0]: pass 't' (TestPattern) has no output 'image' (its "
                        "outputs: color)"));
}

TEST_F(GraphErrors, NoOutputs) {
  EXPECT_THAT(compileError(R"({"passes": {"t": {"type": "TestPattern"}}, "outputs": []})"),
              HasSubstr("test.json: outputs: expected a non-empty array"));
}

TEST_F(GraphErrors, PassNameMustBeIdentifier) {
  EXPECT_THAT(
      compileError(R"({"passes": {"my.pass": {"type": "TestPattern"}}, "outputs": ["t.color"]})"),
      HasSubstr("passes.my.pass: pass names must be identifiers"));
}

TEST_F(GraphErrors, MissingFile) {
  try {
    GraphDesc::load("/nonexistent/graph.json");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("/nonexistent/graph.json: cannot open graph file"));
  }
}

}  // namespace
}  // namespace guidegraph::test
