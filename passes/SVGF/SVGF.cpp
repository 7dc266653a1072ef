// Spatiotemporal variance-guided filtering (Schied et al. 2017) of the path tracer's
// demodulated diffuse and specular illumination, as five kinds of compute dispatch: pack the
// surface (depth, depth gradient, normal), reproject and accumulate colour and luminance
// moments, estimate variance (temporal, or spatial while the history is short), the a-trous
// wavelet iterations, and remodulation with the albedos. The pass keeps its own history: last
// frame's packed surface, moments and history length (double-buffered by frame parity) and
// the colour fed back from one a-trous iteration. docs/svgf.md explains the choices.
#include "SVGF/svgf.h"

#include <algorithm>
#include <memory>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/registry.h"

namespace guidegraph {
namespace {

// History lengths stop counting here (the blend factor is max(alpha, 1 / length), so any cap
// above 1 / alpha behaves the same).
constexpr float kMaxHistory = 64.0f;
// Below this history length the variance is estimated spatially (the paper's 4 frames).
constexpr float kMinTemporalHistory = 4.0f;

class SVGF : public RenderPass {
 public:
  static ParamSchema schema() {
    ParamSchema s;
    s.addFloat("alphaColor", 0.2, 0.001, 1.0,
               "temporal blend of the new colour into the history (exponential moving average; "
               "a running mean while fewer than 1/alpha frames are accumulated)");
    s.addFloat("alphaMoments", 0.2, 0.001, 1.0,
               "temporal blend of the luminance moments that give the variance");
    s.addInt("iterations", 5, 0, 10,
             "a-trous wavelet iterations; iteration i spaces its 5x5 taps 2^i pixels apart");
    s.addInt("feedbackTap", 1, 0, 10,
             "the colour history is the output after this many a-trous iterations (the paper: "
             "1; 0: the unfiltered temporal mean; capped at iterations)");
    s.addFloat("phiColor", 10.0, 0.0, 1e9,
               "luminance edge-stopping: weight exp(-abs(l(p) - l(q)) / (phiColor * stddev))");
    s.addFloat("phiNormal", 128.0, 0.0, 1e4,
               "normal edge-stopping: weight max(0, n(p) . n(q))^phiNormal (0: off)");
    s.addFloat(
        "phiDepth", 1.0, 0.0, 1e9,
        "depth edge-stopping: weight exp(-abs(z(p) - z(q)) / (phiDepth * fwidth(z) * distance))");
    return s;
  }

  void reflect(Reflection& r) const override {
    r.addInput("diffuseIllumination", "diffuse lighting divided by diffuseAlbedo")
        .format(Format::RGBA32F);
    r.addInput("specularIllumination", "specular lighting divided by specularAlbedo")
        .format(Format::RGBA32F);
    r.addInput("diffuseAlbedo", "albedo that remodulates the diffuse result")
        .format(Format::RGBA16F);
    r.addInput("specularAlbedo", "albedo that remodulates the specular result")
        .format(Format::RGBA16F);
    r.addInput("emissive", "emission seen by the camera, added unfiltered").format(Format::RGBA16F);
    r.addInput("normW", "shading normal (edge-stopping, reprojection test)")
        .format(Format::RGBA32F);
    r.addInput("linearZ", "x: view depth (0: no surface), y: its screen-space derivative")
        .format(Format::RG32F);
    r.addInput("mvec", "motion vector: previous minus current position in UV units")
        .format(Format::RG32F);
    r.addInput("posW",
               "world position, for this pixel's depth in the previous camera; without it the "
               "depth test assumes depths did not change")
        .format(Format::RGBA32F)
        .optional();
    r.addOutput("color", "filtered and remodulated radiance").format(Format::RGBA32F);
    r.addOutput("variance",
                "debug: filtered variance of diffuse (r) and specular (g) luminance, history "
                "length (b)")
        .format(Format::RGBA32F);

    // Own history, double-buffered by frame parity where a stage reads last frame's copy
    // while writing this frame's.
    for (const char* n : {"surface0", "surface1"})
      r.addInternal(n, "packed depth, depth gradient, normal").format(Format::RGBA32F).persistent();
    for (const char* n : {"moments0", "moments1"}) {
      r.addInternal(n, "luminance moments: diffuse m1 m2, specular m1 m2")
          .format(Format::RGBA32F)
          .persistent();
    }
    for (const char* n : {"historyLength0", "historyLength1"})
      r.addInternal(n, "frames accumulated per pixel").format(Format::R32F).persistent();
    r.addInternal("historyDiffuse", "diffuse colour fed back from the feedback tap")
        .format(Format::RGBA32F)
        .persistent();
    r.addInternal("historySpecular", "specular colour fed back from the feedback tap")
        .format(Format::RGBA32F)
        .persistent();
    // Ping-pong buffers of the filter chain: colour in rgb, variance in a.
    for (const char* n : {"diffuseA", "specularA", "diffuseB", "specularB"})
      r.addInternal(n, "illumination and variance (filter ping-pong)").format(Format::RGBA32F);
  }

  void compile(CompileContext& ctx) override {
    auto program = [&](const char* file, const char* define) {
      ShaderDefines d = ctx.defines;
      if (define) d[define] = "1";
      return std::make_unique<ComputeProgram>(ctx.device, ctx.shaders, std::string("SVGF/") + file,
                                              d);
    };
    bool hasPosW = ctx.inputFormat("posW") != Format::Unknown;
    pack_ = program("SvgfPack.comp", nullptr);
    reproject_ = program("SvgfReproject.comp", hasPosW ? "HAS_POSW" : nullptr);
    variance_ = program("SvgfVariance.comp", nullptr);
    varianceFeedback_ = program("SvgfVariance.comp", "FEEDBACK");
    atrous_ = program("SvgfAtrous.comp", nullptr);
    atrousFeedback_ = program("SvgfAtrous.comp", "FEEDBACK");
    modulate_ = program("SvgfModulate.comp", nullptr);

    historyValid_ = false;
    parity_ = 0;
  }

  void reset() override { historyValid_ = false; }

  void execute(ExecuteContext& ctx) override {
    if (ctx.resetRequested()) historyValid_ = false;
    uint32_t w = ctx.width, h = ctx.height;
    uint32_t iterations = uint32_t(params().getInt("iterations"));
    uint32_t feedbackTap = std::min(uint32_t(params().getInt("feedbackTap")), iterations);
    std::string cur = std::to_string(parity_), prev = std::to_string(1 - parity_);
    Texture& surface = ctx.texture("surface" + cur);
    Texture& lengthCur = ctx.texture("historyLength" + cur);
    Texture& momentsCur = ctx.texture("moments" + cur);
    Texture* ping[2] = {&ctx.texture("diffuseA"), &ctx.texture("specularA")};
    Texture* pong[2] = {&ctx.texture("diffuseB"), &ctx.texture("specularB")};

    for (ComputeProgram* p :
         {pack_.get(), reproject_.get(), variance_.get(), varianceFeedback_.get(), atrous_.get(),
          atrousFeedback_.get(), modulate_.get()}) {
      // Push constants carry the parameters' names (alphaColor, phiColor, ...); bind sets the
      // pass's own ports, and the stages' intermediates are set below.
      p->setConstants(params());
      ctx.bind(*p);
    }
    pack_->set("packedOut", surface);
    pack_->dispatch(ctx.cmd, w, h);
    ctx.markStage("pack");

    reproject_->setConstant("maxHistory", kMaxHistory);
    reproject_->setConstant("historyValid", historyValid_ ? 1 : 0);
    reproject_->set("surfaceCur", surface);
    reproject_->set("surfacePrev", ctx.texture("surface" + prev));
    reproject_->set("momentsPrev", ctx.texture("moments" + prev));
    reproject_->set("lengthPrev", ctx.texture("historyLength" + prev));
    reproject_->set("diffuseOut", *ping[0]);
    reproject_->set("specularOut", *ping[1]);
    reproject_->set("momentsOut", momentsCur);
    reproject_->set("lengthOut", lengthCur);
    reproject_->dispatch(ctx.cmd, w, h);
    ctx.markStage("reproject");

    ComputeProgram& variance = feedbackTap == 0 ? *varianceFeedback_ : *variance_;
    variance.setConstant("minHistory", kMinTemporalHistory);
    variance.set("diffuseIn", *ping[0]);
    variance.set("specularIn", *ping[1]);
    variance.set("moments", momentsCur);
    variance.set("historyLength", lengthCur);
    variance.set("surface", surface);
    variance.set("diffuseOut", *pong[0]);
    variance.set("specularOut", *pong[1]);
    variance.dispatch(ctx.cmd, w, h);
    ctx.markStage("variance");
    std::swap(ping, pong);  // ping: the latest result

    for (uint32_t i = 0; i < iterations; ++i) {
      bool feedback = i + 1 == feedbackTap;
      ComputeProgram& atrous = feedback ? *atrousFeedback_ : *atrous_;
      atrous.setConstant("stepSize", double(1u << i));
      atrous.set("diffuseIn", *ping[0]);
      atrous.set("specularIn", *ping[1]);
      atrous.set("surface", surface);
      atrous.set("diffuseOut", *pong[0]);
      atrous.set("specularOut", *pong[1]);
      atrous.dispatch(ctx.cmd, w, h);
      ctx.markStage(("atrous" + std::to_string(i)).c_str());
      std::swap(ping, pong);
    }

    modulate_->set("diffuseIn", *ping[0]);
    modulate_->set("specularIn", *ping[1]);
    modulate_->set("historyLength", lengthCur);
    modulate_->dispatch(ctx.cmd, w, h);
    ctx.markStage("modulate");

    historyValid_ = true;
    parity_ = 1 - parity_;
  }

 private:
  bool historyValid_ = false;
  uint32_t parity_ = 0;
  std::unique_ptr<ComputeProgram> pack_, reproject_, variance_, varianceFeedback_, atrous_,
      atrousFeedback_, modulate_;
};

}  // namespace

void registerSVGF(PassRegistry& registry) {
  registry.add<SVGF>("SVGF",
                     "Spatiotemporal variance-guided filtering (Schied et al. 2017) of demodulated "
                     "diffuse and specular illumination, remodulated with the albedos.");
}

}  // namespace guidegraph
