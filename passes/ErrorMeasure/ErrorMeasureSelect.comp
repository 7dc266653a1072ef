#version 460
// Picks the histogram bin that holds the median's rank. After the last byte the prefix is the
// median's key, and the exposure range of HDR-FLIP is set (Andersson et al. 2021, Sec. 4).
#include "error_measure.glsl"

layout(local_size_x = 1) in;
METRICS_BUFFER(, 0);
SCRATCH_BUFFER(, 1);

layout(push_constant) uniform Constants {
  uint digit;
  uint hdrExposureRange;  // 0 (auto): range from the reference; 1 (manual): start/stop below
  uint maxExposures;      // cap on the exposure count
  float startExposure;
  float stopExposure;
  float toneMapKnee;  // x with aces(x) = 0.85: the exposed value that lands near white
} pc;

// Exposures as the paper sets them: the start maps the reference's brightest luminance to the
// tone curve's knee, the stop does so for its median; about one exposure per stop, at least 2.
void setExposures() {
  float yMax = orderedKeyToFloat(scratch.maxKey);
  float yMedian = orderedKeyToFloat(scratch.prefix);
  // Where most of the reference is black the median is 0 and the reference's stop exposure
  // would be infinite: use the dimmest non-zero luminance instead.
  if (!(yMedian > 0.0) && scratch.minPositiveKey != 0xffffffffu) {
    yMedian = orderedKeyToFloat(scratch.minPositiveKey);
  }
  float start = pc.startExposure, stop = pc.stopExposure;
  if (pc.hdrExposureRange == 0u) {
    // An all-black reference has no range at all: evaluate at exposure 0 only.
    start = yMax > 0.0 ? log2(pc.toneMapKnee / yMax) : 0.0;
    stop = yMedian > 0.0 ? log2(pc.toneMapKnee / yMedian) : start;
  }
  uint wanted = uint(clamp(ceil(stop - start), 2.0, 65536.0));
  uint count = min(wanted, pc.maxExposures);
  metrics.header.exposureCount = count;
  metrics.header.exposuresWanted = wanted;
  metrics.header.startExposure = start;
  metrics.header.stopExposure = stop;
  metrics.header.exposureStep = (stop - start) / float(count - 1u);
  metrics.header.medianLuminance = yMedian;
  metrics.header.maxLuminance = yMax;
}

void main() {
  uint rank = scratch.rank;
  uint chosen = 255u;
  for (uint b = 0u; b < 256u; ++b) {
    uint n = scratch.histogram[pc.digit * 256u + b];
    if (rank < n) {
      chosen = b;
      break;
    }
    rank -= n;
  }
  scratch.rank = rank;
  scratch.prefix = (scratch.prefix << 8u) | chosen;
  if (pc.digit == 3u) setExposures();
}
