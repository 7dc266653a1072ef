// Host side of the ErrorMeasure pass: the frame means of its metrics, and the FLIP constants
// the shaders are built with (exposed for tests).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace guidegraph {

class PassRegistry;

void registerErrorMeasure(PassRegistry& registry);

// Means over the frame of an ErrorMeasure pass, reduced on the host in double precision from
// the per-pixel errors in its `metrics` buffer (see parseErrorMetrics).
//   mse     = mean over valid pixels and RGB channels of (t - r)^2
//   relMse  = mean over valid pixels and RGB channels of (t - r)^2 / (r^2 + relMseEpsilon)
//   flip    = mean LDR-FLIP (inputs clamped to [0, 1]) over all pixels
//   hdrFlip = mean HDR-FLIP (max of LDR-FLIP over exposures) over all pixels
// A pixel is invalid when either image has a NaN or infinite channel there: it is left out of
// mse and relMse and scores 1 (maximal) in flip and hdrFlip.
struct ErrorMetrics {
  double mse = 0.0;
  double relMse = 0.0;
  double flip = 0.0;
  double hdrFlip = 0.0;
  uint64_t pixels = 0;
  uint64_t nonFinitePixels = 0;
  // HDR-FLIP's exposure range as evaluated: exposures evaluated, and how many the range asked
  // for (more than `exposures` only when maxExposures capped it).
  float startExposure = 0.0f;
  float stopExposure = 0.0f;
  uint32_t exposures = 0;
  uint32_t exposuresWanted = 0;
  float medianLuminance = 0.0f;
  float maxLuminance = 0.0f;

  // The mean by metric name: "mse", "relmse", "flip" or "hdrflip"; throws for other names.
  double value(const std::string& metric) const;
};

// The means from the bytes of an ErrorMeasure pass's `metrics` buffer, e.g.
//   parseErrorMetrics(readBufferBytes(device, graph.buffer("measure.metrics")))
// The buffer must be a graph output (else the pass may be culled). Its byte layout (a 64-byte
// header, then 4 floats per pixel) is described once, in error_measure.glsl (MetricsHeader);
// ErrorMeasure.cpp mirrors the header with a size check.
// Throws guidegraph::Error when the bytes are shorter than the header, the header's size is 0
// (no frame measured yet) or the pixels it announces do not fit.
ErrorMetrics parseErrorMetrics(std::span<const uint8_t> bytes);

// FLIP's separable filters for a viewing distance in pixels per degree.
struct FlipFilters {
  int spatialRadius = 0;
  int featureRadius = 0;
  // 2 spatialRadius + 1 taps of (Y, Cx, Cz1, Cz2), then 2 featureRadius + 1 taps of
  // (Gaussian, first derivative, second derivative, 0), four floats each.
  std::vector<float> weights;
};
FlipFilters flipFilters(float pixelsPerDegree);

// Pixels per degree of a display `widthPixels` wide and `widthMeters` wide seen from
// `distanceMeters`; FLIP's default is 0.7 m, 3840 px, 0.7 m (about 67.02).
double flipPixelsPerDegree(double distanceMeters, double widthPixels, double widthMeters);

// cmax: the powered HyAB distance of Hunt-adjusted pure green and pure blue.
float flipMaxColorDistance();

// The exposed value x with aces(x) = 0.85, from which HDR-FLIP's exposure range is set.
float flipToneMapKnee();

}  // namespace guidegraph
