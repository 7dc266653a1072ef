// ShaderLibrary: includes, defines, errors as file:line, the SPIR-V cache and reflection.
#include <fstream>

#include "guidegraph/resource.h"
#include "harness.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

void write(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

class Shaders : public ::testing::Test {
 protected:
  void SetUp() override {
    root = tempDir("shaders");
    library =
        std::make_unique<ShaderLibrary>(std::vector<std::filesystem::path>{root}, root / "cache");
  }
  std::filesystem::path root;
  std::unique_ptr<ShaderLibrary> library;
};

const char* kMain = R"(#version 460
#include "lib/value.glsl"
layout(local_size_x = 4, local_size_y = 2) in;
layout(binding = 0, r32f) uniform writeonly image2D result;
layout(binding = 1) readonly buffer Inputs { float values[]; } inputs;
layout(push_constant) uniform Constants { vec4 a; uint b; } pc;
void main() { imageStore(result, ivec2(gl_GlobalInvocationID.xy), vec4(VALUE + inputs.values[0] + pc.a.x)); }
)";

TEST_F(Shaders, CompilesWithIncludeAndDefineAndReflects) {
  write(root / "lib/value.glsl", "#define VALUE float(SCALE)\n");
  write(root / "main.comp", kMain);
  CompiledShader s = library->compile("main.comp", ShaderStage::Compute, {{"SCALE", "2"}});
  ASSERT_FALSE(s.spirv.empty());
  EXPECT_EQ(s.spirv[0], 0x07230203u);
  ASSERT_EQ(s.reflection.bindings.size(), 2u);
  EXPECT_EQ(s.reflection.bindings[0].name, "result");
  EXPECT_EQ(s.reflection.bindings[0].type, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE);
  EXPECT_EQ(s.reflection.bindings[0].imageFormat, Format::R32F);
  EXPECT_TRUE(s.reflection.bindings[0].writable);
  EXPECT_EQ(s.reflection.bindings[1].name, "inputs");
  EXPECT_EQ(s.reflection.bindings[1].type, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
  EXPECT_FALSE(s.reflection.bindings[1].writable);
  EXPECT_EQ(s.reflection.pushConstantSize, 20u);
  EXPECT_EQ(s.reflection.workgroupSize[0], 4u);
  EXPECT_EQ(s.reflection.workgroupSize[1], 2u);
}

TEST_F(Shaders, MissingDefineIsAnErrorWithLocation) {
  write(root / "lib/value.glsl", "#define VALUE float(SCALE)\n");
  write(root / "main.comp", kMain);
  try {
    library->compile("main.comp", ShaderStage::Compute);
    FAIL() << "expected a compile error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr((root / "main.comp").string() + ":7: error:"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("SCALE"));
  }
}

TEST_F(Shaders, ErrorInIncludedFileNamesThatFile) {
  write(root / "lib/broken.glsl", "float f() {\n  return undefinedThing;\n}\n");
  write(root / "main.comp",
        "#version 460\n#include \"lib/broken.glsl\"\nlayout(local_size_x = 1) in;\nvoid main() { "
        "f(); }\n");
  try {
    library->compile("main.comp", ShaderStage::Compute);
    FAIL() << "expected a compile error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("lib/broken.glsl:2: error:"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("undefinedThing"));
  }
}

TEST_F(Shaders, MissingIncludeIsAnError) {
  write(root / "main.comp",
        "#version 460\n#include \"nope.glsl\"\nlayout(local_size_x = 1) in;\nvoid main() {}\n");
  try {
    library->compile("main.comp", ShaderStage::Compute);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("main.comp:2: error:"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("nope.glsl"));
  }
}

TEST_F(Shaders, MissingShaderNamesTheSearchPaths) {
  try {
    library->compile("absent.comp", ShaderStage::Compute);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("absent.comp: shader not found in " + root.string()));
  }
}

TEST_F(Shaders, CacheHitsAndIsInvalidatedByIncludeAndDefines) {
  write(root / "lib/value.glsl", "#define VALUE float(SCALE)\n");
  write(root / "main.comp", kMain);
  EXPECT_FALSE(library->compile("main.comp", ShaderStage::Compute, {{"SCALE", "2"}}).fromCache);
  EXPECT_TRUE(library->compile("main.comp", ShaderStage::Compute, {{"SCALE", "2"}}).fromCache);
  EXPECT_FALSE(library->compile("main.comp", ShaderStage::Compute, {{"SCALE", "3"}}).fromCache);
  // Editing an included file changes the preprocessed text, hence the key.
  write(root / "lib/value.glsl", "#define VALUE (float(SCALE) + 1.0)\n");
  EXPECT_FALSE(library->compile("main.comp", ShaderStage::Compute, {{"SCALE", "2"}}).fromCache);
  EXPECT_EQ(library->compiles(), 3u);
  EXPECT_EQ(library->cacheHits(), 1u);
}

TEST_F(Shaders, ProgramRejectsWrongBindings) {
  write(root / "lib/value.glsl", "#define VALUE 1.0\n");
  write(root / "main.comp", kMain);
  Device& device = sharedDevice();
  ComputeProgram program(device, *library, "main.comp");
  Texture fake;
  fake.name = "fake";
  fake.format = Format::RGBA32F;
  try {
    program.set("result", fake);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("image 'result' is declared r32f but texture 'fake' is rgba32f"));
  }
  try {
    program.set("nothing", fake);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("no descriptor named 'nothing' (the shader declares: result, inputs)"));
  }
  struct Wrong {
    float x;
  } wrong{};
  EXPECT_THROW(program.setConstants(wrong), Error);
  device.clearValidationMessages();
}

TEST(ShaderVariables, PortsBindToTheirNameOrTheNameAndAnUnderscoreWhereGlslReservesIt) {
  EXPECT_EQ(shaderVariableOf("color"), "color");
  EXPECT_EQ(shaderVariableOf("mixtureMoments"), "mixtureMoments");
  EXPECT_EQ(shaderVariableOf("input"), "input_");
  EXPECT_EQ(shaderVariableOf("output"), "output_");
}

}  // namespace
}  // namespace guidegraph::test

namespace guidegraph::test {
namespace {

class NamedPushConstants : public GraphTest {};

TEST_F(NamedPushConstants, ParametersFillTheMembersOfTheirName) {
  ComputeProgram program(device, *shaders, "harness/push_constants.comp");
  std::vector<std::string> names;
  for (const PushConstantMember& m : program.reflection().pushConstants) names.push_back(m.name);
  EXPECT_THAT(names, ::testing::ElementsAre("exposure", "bounces", "enabled", "mode", "jitter",
                                            "hostOnly"));
  ParamSchema schema;
  schema.addFloat("exposure", 0.0, -20.0, 20.0, "");
  schema.addInt("bounces", 4, -8, 64, "");
  schema.addBool("enabled", false, "");
  schema.addChoice("mode", "a", {"a", "b", "c"}, "");
  schema.addFloat("jitter", 0.5, 0.0, 1.0, "");  // a vec2 member: ignored
  schema.addInt("unused", 1, 0, 2, "");          // no member: ignored
  Params params(&schema, {{"exposure", -1.5},
                          {"bounces", -3},
                          {"enabled", true},
                          {"mode", "c"},
                          {"jitter", 0.5},
                          {"unused", 1}});
  program.setConstants(params);
  program.setConstant("hostOnly", 4000000000.0);  // above INT32_MAX: a uint takes it
  program.setConstant("jitter", {0.25, 0.75});
  EXPECT_TRUE(program.hasConstant("jitter"));
  EXPECT_FALSE(program.hasConstant("unused"));
  EXPECT_THAT([&] { program.setConstant("jitter", 0.5); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("has 2 components; 1 given")));
  EXPECT_THAT([&] { program.setConstant("nothere", 1); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("no push constant named")));
  EXPECT_THAT([&] { program.setConstant("hostOnly", -1); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("does not fit")));
  EXPECT_THROW(program.setConstant("bounces", 0.5), Error);
  HostBuffer echo(device, 7 * sizeof(float));
  program.set("echo", echo.buffer());
  dispatchAndWait(device, program, 1);
  EXPECT_THAT(echo.read<float>(7),
              ::testing::ElementsAre(-1.5f, -3.0f, 1.0f, 2.0f, 0.25f, 4e9f, 0.75f));
  for (const auto& m : device.validationMessages()) ADD_FAILURE() << m.text;
}

}  // namespace
}  // namespace guidegraph::test
