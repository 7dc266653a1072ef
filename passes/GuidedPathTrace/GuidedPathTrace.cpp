// The path tracer whose first bounce can be guided. With "guiding": false it is the unbiased
// baseline (BSDF sampling, NEE with MIS, Russian roulette); it always writes the VPL buffer Π
// that MixtureTrain learns from.
#include "common/gbuffer_channels.h"
#include "common/guiding_lobes.h"
#include "common/world_guide.h"
#include "guidegraph/compute_pass.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"
#include "guidegraph/scene_resources.h"

namespace guidegraph {
namespace {

// Bytes of one VPL (common/vpl.glsl: three vec4).
constexpr uint64_t kVplBytes = 48;
// Bytes of one probe sample (firstBounce "uniform"): three vec4 (GuidedPathTrace.comp).
constexpr uint64_t kProbeBytes = 48;

class GuidedPathTrace : public ComputePass {
 public:
  GuidedPathTrace() : ComputePass("GuidedPathTrace/GuidedPathTrace.comp") {}

  static ParamSchema schema() {
    ParamSchema s;
    s.addBool("guiding", false, "sample the first bounce from the learned mixture").recompiles =
        true;
    s.addInt("maxBounces", 4, 1, 64, "surface interactions after the first hit");
    s.addInt("rouletteDepth", 3, 1, 64, "bounces before Russian roulette may end a path");
    s.addFloat("clamp", 0.0, 0.0, 1e9,
               "clamp each contribution's largest channel (0: off; biased)");
    s.addFloat("guidingMinRoughness", 0.05, 0.0, 1.0,
               "materials smoother than this sample the BRDF only at the first bounce");
    s.addFloat("guidingOffWeight", 0.0, 0.0, 0.5,
               "a pixel (or world cell) whose learned mixing weight pi is at most this traces "
               "unguided: the guide removes too little variance there to pay for itself (0: "
               "guide wherever trained)");
    addGuidingLobesParam(s);
    s.addBool("vplMisWeighted", false,
              "the VPL's radiance counts emission hit by the first bounce with its MIS weight "
              "(what this strategy adds to the pixel), not whole");
    s.addChoice("firstBounce", "mixture", {"mixture", "uniform"},
                "mixture: the BRDF, or the learned mixture when guiding; uniform: uniform over "
                "the hemisphere (the bench-ceiling's probe; not with guiding)")
        .recompiles = true;
    s.addBool("worldGuiding", false,
              "sample the bounces after the first from the world-space guide (WorldGuide's "
              "cells) and write its training samples")
        .recompiles = true;
    s.addFloat("worldGlossyRoughness", 0.5, 0.0, 2.0,
               "materials with roughness below this are glossy: a world cell's pi is capped "
               "there by worldGlossyMaxWeight");
    s.addFloat("worldGlossyMaxWeight", 0.5, 0.0, 1.0,
               "the largest pi of a world cell at a glossy vertex (the BRDF keeps the rest)");
    return s;
  }

  void reflect(Reflection& r) const override {
    addGBufferInputs(r, {"posW", "normW", "faceNormalW", "baseColor", "specRough", "emissive"});
    r.addOutput("color", "radiance estimate, 1 sample per pixel").format(Format::RGBA32F);
    r.addOutput("diffuseIllumination", "diffuse lighting divided by diffuseAlbedo")
        .format(Format::RGBA32F);
    r.addOutput("specularIllumination", "specular lighting divided by specularAlbedo")
        .format(Format::RGBA32F);
    r.addOutput("diffuseAlbedo", "demodulation albedo of the diffuse lobe").format(Format::RGBA16F);
    r.addOutput("specularAlbedo", "demodulation albedo of the specular lobe")
        .format(Format::RGBA16F);
    r.addOutputBuffer("vpl", "per pixel: first bounce's next hit, its radiance, strategy and pdf")
        .bytesPerPixel(kVplBytes);
    // Only the uniform probe writes it (guidegraph bench-ceiling).
    if (params().getString("firstBounce") == "uniform") {
      r.addOutputBuffer(
           "probe",
           "per pixel: the first bounce's square point, its radiance beyond and at the "
           "first segment, light and BRDF pdfs, and the next-event sample (three vec4)")
          .bytesPerPixel(kProbeBytes);
    }
    // Read only when guiding: unguided, the mixture passes feeding them are culled.
    bool guiding = params().getBool("guiding");
    guidingPort(r.addInput("mixtureMoments", "reprojected moments E[X], E[Y], E[X^2], E[Y^2]"),
                params())
        .ignored(!guiding);
    guidingPort(r.addInput("mixtureState", "reprojected E[XY], pi, k, mean weight"), params())
        .ignored(!guiding);
    if (params().getBool("worldGuiding")) {
      r.addInputBuffer("worldCells", "last frame's world-guide cells (WorldGuide.cells, history)");
      r.addOutputBuffer("worldSamples",
                        "per pixel: four path vertices' sampled directions and what came back "
                        "(WorldGuide trains on them)")
          .bytesPerPixel(kWorldSamplesPerPixel * kWorldSampleBytes);
    }
  }

  void addDefines(const CompileContext& ctx, ShaderDefines& defines) const override {
    if (!ctx.scene) throw Error("GuidedPathTrace needs a scene (render with --scene)");
    defineGuidingLobes(defines, params());
    bool uniform = params().getString("firstBounce") == "uniform";
    if (uniform && params().getBool("guiding"))
      throw Error("GuidedPathTrace: firstBounce \"uniform\" cannot be combined with guiding");
    if (params().getBool("guiding"))
      defines.insert_or_assign("GUIDED_FIRST_BOUNCE", std::string("1"));
    if (uniform) defines.insert_or_assign("UNIFORM_FIRST_BOUNCE", std::string("1"));
    if (params().getBool("worldGuiding"))
      defines.insert_or_assign("WORLD_GUIDING", std::string("1"));
  }
};

}  // namespace

void registerGuidedPathTrace(PassRegistry& registry) {
  registry.add<GuidedPathTrace>(
      "GuidedPathTrace",
      "Path tracer from the G-buffer's first hit: glTF BRDF, NEE of every light with MIS, "
      "Russian roulette; writes the VPL buffer for guiding.");
}

}  // namespace guidegraph
