#version 460
// Echoes its push constants, for the named-constants test (ShaderProgram::setConstants).
layout(local_size_x = 1) in;

layout(std430, binding = 0) writeonly buffer Echo { float values[]; } echo;

layout(push_constant) uniform Constants {
  float exposure;
  int bounces;
  uint enabled;
  uint mode;
  vec2 jitter;     // a vector: not filled from parameters, set by setConstant
  uint hostOnly;   // no parameter of this name: set by setConstant
} pc;

void main() {
  echo.values[0] = pc.exposure;
  echo.values[1] = float(pc.bounces);
  echo.values[2] = float(pc.enabled);
  echo.values[3] = float(pc.mode);
  echo.values[4] = pc.jitter.x;
  echo.values[5] = float(pc.hostOnly);
  echo.values[6] = pc.jitter.y;
}
