// The constants and cells buffer every WorldGuide dispatch shares.
#include "common/world_guide.glsl"

// Named as WorldGuide's parameters, which fill them; cellSize (in world units here, a
// fraction of the scene's diagonal in the schema), frame and samples are the pass's.
layout(push_constant) uniform Constants {
  uint capacity;    // cells
  uint normalBins;  // normal bins per cube face side
  uint probes;     // slots tried per key
  uint maxAge;     // frames a cell no sample reaches survives
  float cellSize;  // world units
  uint frame;      // this frame's number, from 1
  uint samples;    // samples in the trace's buffer
  uint sampleInterval;  // each workgroup's samples are binned in one frame of this many
  GUIDING_TRAINING_CONSTANTS  // the stepwise rule's (guiding.glsl)
} pc;
