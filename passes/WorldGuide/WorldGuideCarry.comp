#version 460
// Carries last frame's cells into this frame's buffer: a cell no sample has reached for
// maxAge frames is evicted (its slot empty), every cell's sample counts start at 0, and a
// buffer laid out differently (the first frame, changed parameters) starts empty.
#include "world_guide_cells.glsl"

layout(local_size_x = 64) in;
layout(binding = 0, std430) readonly buffer PrevCells {
  WorldGuideHeader header;
  WorldCell cells[];
} prevCells;
layout(binding = 1, std430) writeonly buffer Cells {
  WorldGuideHeader header;
  WorldCell cells[];
} cells;

WorldCell emptyCell() {
  GuidingState s = guidingInitialState();
  return WorldCell(uvec4(0u), s.moments, s.extra);
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  WorldGuideHeader prev = prevCells.header;
  bool sameLayout = prev.info.x == pc.capacity && prev.info.y == pc.normalBins &&
                    prev.info.z == pc.probes && prev.geometry.x == pc.cellSize;
  if (i == 0u) {
    // Member by member: glslang emits an invalid store for a whole struct here.
    cells.header.info = uvec4(pc.capacity, pc.normalBins, pc.probes, pc.frame);
    cells.header.geometry = vec4(pc.cellSize, 1.0 / pc.cellSize, 0.0, 0.0);
    cells.header.stats = uvec4(0u);
    cells.header.reserved = uvec4(0u);
  }
  if (i >= pc.capacity) return;
  WorldCell c = emptyCell();
  if (sameLayout) {
    // Member by member again (a struct loaded from a buffer has the buffer's layout type).
    c.keyAge = prevCells.cells[i].keyAge;
    c.moments = prevCells.cells[i].moments;
    c.extra = prevCells.cells[i].extra;
  }
  bool stale = pc.frame - c.keyAge.y > pc.maxAge;
  bool finite = guidingStateFinite(GuidingState(c.moments, c.extra));
  if (c.keyAge.x == 0u || stale || !finite) c = emptyCell();
  c.keyAge.zw = uvec2(0u);
  cells.cells[i].keyAge = c.keyAge;
  cells.cells[i].moments = c.moments;
  cells.cells[i].extra = c.extra;
}
