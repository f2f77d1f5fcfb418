// AVX2 sweeps: eight constraints of one colour per step. Within a colour no two
// constraints write the same particle, so gathering eight particles, updating them and
// scattering them back is exactly the scalar loop reordered. Every lane performs the
// kernels' operations (systems/distance_kernel.hpp, systems/bending_kernel.hpp) in the same
// order, without fused multiply-add, so the results are bit-identical to the scalar path.
#include <immintrin.h>

// Lanes travel by value only between functions compiled for AVX2: the ABI note does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

#include "systems/bending_system.hpp"
#include "systems/simd.hpp"
#include "systems/stretch_system.hpp"

namespace crease {

bool cpuHasAvx2() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

#if defined(__x86_64__) || defined(__i386__)
// Only these functions are compiled for AVX2 (target attribute, not a flag on the file): no
// inline function the scalar path shares can be emitted here with AVX2 instructions.
#define CREASE_AVX2 __attribute__((target("avx2")))
namespace {

// Eight float4 particles -> four registers (x, y, z, w), lane k = particle k.
struct Lanes {
  __m256 c[4];  // x, y, z, w
};

CREASE_AVX2 inline __m256 loadPair(const Vec4f& low, const Vec4f& high) {
  return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(low.data())), _mm_load_ps(high.data()), 1);
}

CREASE_AVX2 inline Lanes gather(const Vec4f* p, const uint32_t* idx) {
  const __m256 r0 = loadPair(p[idx[0]], p[idx[4]]), r1 = loadPair(p[idx[1]], p[idx[5]]);
  const __m256 r2 = loadPair(p[idx[2]], p[idx[6]]), r3 = loadPair(p[idx[3]], p[idx[7]]);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  return {{_mm256_shuffle_ps(t0, t2, 0x44), _mm256_shuffle_ps(t0, t2, 0xEE), _mm256_shuffle_ps(t1, t3, 0x44),
           _mm256_shuffle_ps(t1, t3, 0xEE)}};
}

// Writes the lanes back, except particles with w = 0 (pinned: never written, see
// projectDistance).
CREASE_AVX2 inline void scatter(Vec4f* p, const uint32_t* idx, const Lanes& l) {
  const __m256 t0 = _mm256_unpacklo_ps(l.c[0], l.c[1]), t1 = _mm256_unpackhi_ps(l.c[0], l.c[1]);
  const __m256 t2 = _mm256_unpacklo_ps(l.c[2], l.c[3]), t3 = _mm256_unpackhi_ps(l.c[2], l.c[3]);
  const __m256 rows[4] = {_mm256_shuffle_ps(t0, t2, 0x44), _mm256_shuffle_ps(t0, t2, 0xEE),
                          _mm256_shuffle_ps(t1, t3, 0x44), _mm256_shuffle_ps(t1, t3, 0xEE)};
  const int moving = _mm256_movemask_ps(_mm256_cmp_ps(l.c[3], _mm256_setzero_ps(), _CMP_NEQ_UQ));
  for (int k = 0; k < 4; ++k) {
    if (moving & (1 << k)) _mm_store_ps(p[idx[k]].data(), _mm256_castps256_ps128(rows[k]));
    if (moving & (1 << (k + 4))) _mm_store_ps(p[idx[k + 4]].data(), _mm256_extractf128_ps(rows[k], 1));
  }
}

CREASE_AVX2 inline __m256 neg(__m256 v) { return _mm256_xor_ps(v, _mm256_set1_ps(-0.0f)); }

CREASE_AVX2 inline __m256 dot3(const __m256* a, const __m256* b) {
  return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])), _mm256_mul_ps(a[2], b[2]));
}

CREASE_AVX2 inline void cross3(const __m256* a, const __m256* b, __m256* out) {
  out[0] = _mm256_sub_ps(_mm256_mul_ps(a[1], b[2]), _mm256_mul_ps(a[2], b[1]));
  out[1] = _mm256_sub_ps(_mm256_mul_ps(a[2], b[0]), _mm256_mul_ps(a[0], b[2]));
  out[2] = _mm256_sub_ps(_mm256_mul_ps(a[0], b[1]), _mm256_mul_ps(a[1], b[0]));
}

// projectBendingAlongNormal (r = 0) on eight stencils, lanes of solveBendingAvx2's block.
CREASE_AVX2 inline void projectAlongNormal8(Lanes* x, const Lanes& K, const __m256* a, __m256 at, __m256 denom,
                                            float* const* lambdas) {
  const __m256 zero = _mm256_setzero_ps();
  __m256 e[3], u[3], q[3], c0[3], c1[3], g[3], fold[3], d[3];
  for (int k = 0; k < 3; ++k) {
    e[k] = _mm256_sub_ps(x[1].c[k], x[0].c[k]);
    u[k] = _mm256_sub_ps(x[2].c[k], x[0].c[k]);
    q[k] = _mm256_sub_ps(x[3].c[k], x[0].c[k]);
  }
  cross3(e, u, c0);
  cross3(q, e, c1);
  const __m256 s0 = dot3(c0, c0), s1 = dot3(c1, c1);
  const __m256 l0 = _mm256_sqrt_ps(s0), l1 = _mm256_sqrt_ps(s1);
  const __m256 open = _mm256_cmp_ps(dot3(c0, c1), zero, _CMP_GE_OQ);
  for (int k = 0; k < 3; ++k) g[k] = _mm256_sub_ps(_mm256_mul_ps(l1, c0[k]), _mm256_mul_ps(l0, c1[k]));
  cross3(e, g, fold);
  for (int k = 0; k < 3; ++k)
    d[k] = _mm256_blendv_ps(fold[k], _mm256_add_ps(_mm256_mul_ps(l1, c0[k]), _mm256_mul_ps(l0, c1[k])), open);
  const __m256 dd = dot3(d, d);
  const __m256 valid = _mm256_and_ps(
      _mm256_and_ps(_mm256_cmp_ps(denom, zero, _CMP_GT_OQ), _mm256_cmp_ps(dd, zero, _CMP_GT_OQ)),
      _mm256_and_ps(_mm256_cmp_ps(s0, zero, _CMP_GT_OQ), _mm256_cmp_ps(s1, zero, _CMP_GT_OQ)));
  __m256 c = zero, l = zero, lambda[3];
  for (int k = 0; k < 3; ++k) {
    __m256 v = _mm256_mul_ps(K.c[0], x[0].c[k]);
    for (int i = 1; i < 4; ++i) v = _mm256_add_ps(v, _mm256_mul_ps(K.c[i], x[i].c[k]));
    c = _mm256_add_ps(c, _mm256_mul_ps(d[k], v));
    lambda[k] = _mm256_loadu_ps(lambdas[k]);
    l = _mm256_add_ps(l, _mm256_mul_ps(d[k], lambda[k]));
  }
  const __m256 dl = _mm256_div_ps(neg(_mm256_add_ps(c, _mm256_mul_ps(at, l))), _mm256_mul_ps(denom, dd));
  // A lane the scalar kernel returns from keeps its values (a blend, not + 0: -0 stays -0).
  for (int k = 0; k < 3; ++k) {
    const __m256 step = _mm256_mul_ps(dl, d[k]);
    for (int i = 0; i < 4; ++i)
      x[i].c[k] = _mm256_blendv_ps(x[i].c[k], _mm256_add_ps(x[i].c[k], _mm256_mul_ps(a[i], step)), valid);
    _mm256_storeu_ps(lambdas[k], _mm256_blendv_ps(lambda[k], _mm256_add_ps(lambda[k], step), valid));
  }
}

}  // namespace

CREASE_AVX2 void solveStretchAvx2(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec4f* p = ps.predicted.data();
  const __m256 vInvH2 = _mm256_set1_ps(invH2), eps = _mm256_set1_ps(1e-12f), zero = _mm256_setzero_ps();
  const bool compliant = es.compliant();
  size_t e = begin;
  for (; e + 8 <= end; e += 8) {
    uint32_t ia[8], ib[8];
    for (int k = 0; k < 8; ++k) ia[k] = es.particles[e + k][0], ib[k] = es.particles[e + k][1];
    Lanes a = gather(p, ia), b = gather(p, ib);
    const __m256 at = compliant ? _mm256_mul_ps(_mm256_loadu_ps(&es.compliance[e]), vInvH2) : zero;
    const __m256 lambda = compliant ? _mm256_loadu_ps(&es.lambda[e]) : zero;
    __m256 d[3];
    for (int c = 0; c < 3; ++c) d[c] = _mm256_sub_ps(a.c[c], b.c[c]);
    const __m256 len = _mm256_sqrt_ps(
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(d[0], d[0]), _mm256_mul_ps(d[1], d[1])), _mm256_mul_ps(d[2], d[2])));
    const __m256 denom = _mm256_add_ps(_mm256_add_ps(a.c[3], b.c[3]), at);
    const __m256 valid = _mm256_and_ps(_mm256_cmp_ps(len, eps, _CMP_GT_OQ), _mm256_cmp_ps(denom, zero, _CMP_GT_OQ));
    const __m256 violation = _mm256_sub_ps(len, _mm256_loadu_ps(&es.restLength[e]));
    const __m256 dl =
        _mm256_and_ps(valid, _mm256_div_ps(neg(_mm256_add_ps(violation, _mm256_mul_ps(at, lambda))), denom));
    const __m256 s = _mm256_and_ps(valid, _mm256_div_ps(dl, len));
    const __m256 sa = _mm256_mul_ps(a.c[3], s), sb = _mm256_mul_ps(b.c[3], s);
    for (int c = 0; c < 3; ++c) {
      a.c[c] = _mm256_add_ps(a.c[c], _mm256_mul_ps(sa, d[c]));
      b.c[c] = _mm256_sub_ps(b.c[c], _mm256_mul_ps(sb, d[c]));
    }
    scatter(p, ia, a);
    scatter(p, ib, b);
    if (compliant) _mm256_storeu_ps(&es.lambda[e], _mm256_add_ps(lambda, dl));
  }
  solveStretch(es, ps, e, end, invH2);
}

CREASE_AVX2 void solveBendingAvx2(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  Vec4f* p = ps.predicted.data();
  const __m256 vInvH2 = _mm256_set1_ps(invH2), zero = _mm256_setzero_ps();
  static const uint32_t kSequence[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  size_t s = begin;
  for (; s + 8 <= end; s += 8) {
    // Stencils that bend along their normal only come eight to a block (one sheet's), or the
    // block is solved by the scalar loop.
    int alongNormal = 0;
    if (!ss.alongNormal.empty())
      for (int k = 0; k < 8; ++k) alongNormal |= ss.alongNormal[s + k] << k;
    if (alongNormal != 0 && alongNormal != 0xFF) {
      solveBending(ss, ps, s, s + 8, invH2);
      continue;
    }
    uint32_t idx[4][8];
    for (int k = 0; k < 8; ++k)
      for (int v = 0; v < 4; ++v) idx[v][k] = ss.particles[s + k][v];
    Lanes x[4] = {gather(p, idx[0]), gather(p, idx[1]), gather(p, idx[2]), gather(p, idx[3])};
    // K of eight stencils, transposed like positions: K.c[v] lane k = stencil k's weight v.
    const Lanes K = gather(ss.K.data() + s, kSequence);
    const __m256 at = _mm256_mul_ps(_mm256_loadu_ps(&ss.compliance[s]), vInvH2);
    __m256 denom = _mm256_mul_ps(x[0].c[3], _mm256_mul_ps(K.c[0], K.c[0]));
    for (int v = 1; v < 4; ++v) denom = _mm256_add_ps(denom, _mm256_mul_ps(x[v].c[3], _mm256_mul_ps(K.c[v], K.c[v])));
    denom = _mm256_add_ps(denom, at);
    const __m256 valid = _mm256_cmp_ps(denom, zero, _CMP_GT_OQ);
    __m256 a[4];
    for (int v = 0; v < 4; ++v) a[v] = _mm256_mul_ps(x[v].c[3], K.c[v]);
    float* lambdas[3] = {&ss.lambdaX[s], &ss.lambdaY[s], &ss.lambdaZ[s]};
    if (alongNormal) {
      projectAlongNormal8(x, K, a, at, denom, lambdas);
      for (int v = 0; v < 4; ++v) scatter(p, idx[v], x[v]);
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      __m256 val = _mm256_mul_ps(K.c[0], x[0].c[c]);
      // (The scalar kernel subtracts r = 0 here: x - 0 is x bit for bit, so nothing to mirror.)
      for (int v = 1; v < 4; ++v) val = _mm256_add_ps(val, _mm256_mul_ps(K.c[v], x[v].c[c]));
      const __m256 lambda = _mm256_loadu_ps(lambdas[c]);
      const __m256 dl = _mm256_and_ps(valid, _mm256_div_ps(neg(_mm256_add_ps(val, _mm256_mul_ps(at, lambda))), denom));
      for (int v = 0; v < 4; ++v) x[v].c[c] = _mm256_add_ps(x[v].c[c], _mm256_mul_ps(a[v], dl));
      _mm256_storeu_ps(lambdas[c], _mm256_add_ps(lambda, dl));
    }
    for (int v = 0; v < 4; ++v) scatter(p, idx[v], x[v]);
  }
  solveBending(ss, ps, s, end, invH2);
}
#else
void solveStretchAvx2(EdgeStore& es, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  solveStretch(es, ps, begin, end, invH2);
}
void solveBendingAvx2(StencilStore& ss, ParticleStore& ps, size_t begin, size_t end, float invH2) {
  solveBending(ss, ps, begin, end, invH2);
}
#endif

}  // namespace crease
