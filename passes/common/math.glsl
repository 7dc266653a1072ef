// Constants, shading frames and float classification shared by the sampling code.
#ifndef GUIDEGRAPH_MATH_GLSL
#define GUIDEGRAPH_MATH_GLSL

const float PI = 3.14159265358979323846;
const float TWO_PI = 6.28318530717958647692;
const float INV_PI = 0.31830988618379067154;
const float INV_TWO_PI = 0.15915494309189533577;
const float PI_OVER_2 = 1.57079632679489661923;
const float PI_OVER_4 = 0.78539816339744830962;
const float SQRT_TWO = 1.41421356237309504880;

// A right-handed frame (t, b, n) around the unit vector n (Duff et al. 2017, "Building an
// Orthonormal Basis, Revisited"). Branchless apart from the sign, and a pure function of n, so
// equal normals always give equal frames.
void orthonormalBasis(vec3 n, out vec3 t, out vec3 b) {
  // Not sign(): it is 0 at n.z == 0, which would divide by zero below.
  float s = n.z >= 0.0 ? 1.0 : -1.0;
  float a = -1.0 / (s + n.z);
  float c = n.x * n.y * a;
  t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
  b = vec3(c, s + n.y * n.y * a, -n.y);
}

vec3 toLocal(vec3 v, vec3 t, vec3 b, vec3 n) { return vec3(dot(v, t), dot(v, b), dot(v, n)); }

vec3 toWorld(vec3 v, vec3 t, vec3 b, vec3 n) { return v.x * t + v.y * b + v.z * n; }

// Classified from the bits: compilers may assume float arithmetic never meets NaN or Inf and
// fold isnan()/isinf() away, but they never do that to integer tests.
bool isFiniteFloat(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }

bool isNanFloat(float x) { return (floatBitsToUint(x) & 0x7fffffffu) > 0x7f800000u; }

bool isInfFloat(float x) { return (floatBitsToUint(x) & 0x7fffffffu) == 0x7f800000u; }

bool isFiniteVec(vec3 v) { return isFiniteFloat(v.x) && isFiniteFloat(v.y) && isFiniteFloat(v.z); }

float sqr(float x) { return x * x; }

float safeSqrt(float x) { return sqrt(max(x, 0.0)); }

#endif
