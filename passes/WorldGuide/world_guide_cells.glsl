// The constants and cells buffer every WorldGuide dispatch shares.
#include "common/world_guide.glsl"

layout(push_constant) uniform Constants {
  uint capacity;   // cells
  uint side;       // normal bins per cube face side
  uint probes;     // slots tried per key
  uint maxAge;     // frames a cell no sample reaches survives
  float cellSize;  // world units
  uint frame;      // this frame's number, from 1
  uint samples;    // samples in the trace's buffer
  // The stepwise training rule (guiding.glsl's GuidingTraining).
  float stepExponent;
  float priorStrength;
  float priorVariance;
  uint fitVariance;
  uint varianceWeight;
  float outlierClamp;
  float lightingTest;
} pc;
