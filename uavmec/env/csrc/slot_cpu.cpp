// The fast mode's CPU slot: SPEC §3–§9 and the observations, 16 (or 8) environments at a time.
//
// A second transcription of TwoHopAoIEnv._transition (uavmec/env/two_hop.py, the
// reference, with uavmec/physics). It walks the batch in blocks of
// W environments, one per lane of a vector (W = 16 with AVX-512F, a 512-bit vector, else 8,
// 256-bit): every scalar of the slot is a vector of W floats or int32s (GCC vector types),
// so one instruction does the op for W environments. A block's state, actions and
// randomness are transposed into tiles [feature][lane], its intermediates (≈ 7.5 kB per
// env) stay in L1/L2, and each output is written once, transposed back to the env's
// batch-first layout (every float and int64 output streamed past the caches;
// docs/performance.md). Same operation order as the tensor code where float32 rounding
// could differ; built with -ffp-contract=off so that no multiply-add is fused. Held equal
// to the eager env by tests/test_env_cpu_kernel.py.
//
// Python scalars reach torch's float32 ops rounded to float32; the wrapper
// (uavmec/env/cpu_kernel.py) passes every constant as the double Python computes,
// and it is rounded here, once, the same way.

#include <torch/extension.h>
#include <ATen/Parallel.h>

#include <algorithm>
#if defined(__AVX2__)
#include <immintrin.h>
#endif
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

// Profiling hook: built with -DUAVMEC_STOP=i (UAVMEC_KERNEL_CFLAGS, see cpu_kernel.py),
// each block of environments stops before step i + 1 of block_envs (1: after the motion and
// the loads, ..., 4: after the service, 5: before the observations, 6: before the outputs
// are stored, 7: before the observations and state are streamed out; 0: outputs
// allocated, nothing run),
// so that timing the builds splits a step's cost by stage (docs/performance.md). The
// outputs of such a build are garbage.

namespace {

constexpr int64_t STAGE_UPLOAD = 0, STAGE_UAV_COMPUTE = 1, STAGE_FORWARD = 2,
                  STAGE_BS_COMPUTE = 3;

// Scenario constants, in the order of uavmec.env.cpu_kernel.kernel_params.
struct Params {
  int64_t M, K, L, F, noma_users, T;
  bool fading, uav_compute, voronoi;
  int64_t obs_code;  // the observations' dtype: 0 float32, 1 float16, 2 bfloat16
  float max_step, area, min_sep, coverage, alt2, beta0, dev_power, noise, hop1_bw, slot;
  float bs_x, bs_y, dz2, uav_power, hop2_bw, uav_cpu, bs_cpu, finish_tol;
  float one_minus_lam, mu_lam, lam, data_lo, data_span, cyc_lo, cyc_span;
  float aoi_scale, rate_ref, hop2_ref, mean_c, mean_d, T_f;
  float neg_reward_scale, penalty, tiny_len, tiny_sum;

  Params(const std::vector<int64_t>& i, const std::vector<double>& f) {
    TORCH_CHECK(i.size() == 10 && f.size() == 35, "uavmec slot kernel: bad parameter count");
    M = i[0]; K = i[1]; L = i[2]; F = i[3]; noma_users = i[4]; T = i[5];
    fading = i[6] != 0; uav_compute = i[7] != 0; voronoi = i[8] != 0;
    obs_code = i[9];
    TORCH_CHECK(obs_code >= 0 && obs_code <= 2, "uavmec slot kernel: obs dtype code 0, 1 or 2");
    float* dst[] = {&max_step, &area, &min_sep, &coverage, &alt2, &beta0, &dev_power, &noise,
                    &hop1_bw, &slot, &bs_x, &bs_y, &dz2, &uav_power, &hop2_bw, &uav_cpu,
                    &bs_cpu, &finish_tol, &one_minus_lam, &mu_lam, &lam, &data_lo,
                    &data_span, &cyc_lo, &cyc_span, &aoi_scale, &rate_ref, &hop2_ref,
                    &mean_c, &mean_d, &T_f, &neg_reward_scale, &penalty, &tiny_len,
                    &tiny_sum};
    constexpr size_t n_dst = sizeof(dst) / sizeof(dst[0]);
    static_assert(n_dst == 35, "parameter list");
    for (size_t j = 0; j < n_dst; ++j) *dst[j] = static_cast<float>(f[j]);
  }
};

// log2 and log1p over n contiguous floats with the SLEEF functions torch's AVX-512
// kernels call (Vectorized<float>::log2 / log1p), 16 lanes at a time (8 with AVX2
// only), so the results are the eager env's bit for bit wherever its loops run
// vectorised (all but their last < 2 vectors, which use std::). Without AVX2, std::.
#if defined(__AVX512F__)
extern "C" __m512 Sleef_log2f16_u10(__m512);
extern "C" __m512 Sleef_log1pf16_u10(__m512);
template <typename Fn>
inline void map16(const float* in, float* out, int64_t n, Fn fn) {
  for (int64_t i = 0; i < n; i += 16) {
    const int64_t c = std::min<int64_t>(16, n - i);
    const __mmask16 mask = static_cast<__mmask16>((1u << c) - 1u);
    const __m512 x = _mm512_mask_loadu_ps(_mm512_set1_ps(1.f), mask, in + i);
    _mm512_mask_storeu_ps(out + i, mask, fn(x));
  }
}
inline void log2_n(const float* in, float* out, int64_t n) { map16(in, out, n, Sleef_log2f16_u10); }
inline void log1p_n(const float* in, float* out, int64_t n) {
  map16(in, out, n, Sleef_log1pf16_u10);
}
#elif defined(__AVX2__)
extern "C" __m256 Sleef_log2f8_u10(__m256);
extern "C" __m256 Sleef_log1pf8_u10(__m256);
template <typename Fn>
inline void map8(const float* in, float* out, int64_t n, Fn fn) {
  alignas(32) float buf[8];
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(out + i, fn(_mm256_loadu_ps(in + i)));
  for (; i < n; i += 8) {
    const int64_t c = std::min<int64_t>(8, n - i);
    for (int64_t j = 0; j < 8; ++j) buf[j] = j < c ? in[i + j] : 1.f;
    _mm256_store_ps(buf, fn(_mm256_load_ps(buf)));
    std::copy(buf, buf + c, out + i);
  }
}
inline void log2_n(const float* in, float* out, int64_t n) { map8(in, out, n, Sleef_log2f8_u10); }
inline void log1p_n(const float* in, float* out, int64_t n) { map8(in, out, n, Sleef_log1pf8_u10); }
#else
inline void log2_n(const float* in, float* out, int64_t n) {
  for (int64_t i = 0; i < n; ++i) out[i] = std::log2(in[i]);
}
inline void log1p_n(const float* in, float* out, int64_t n) {
  for (int64_t i = 0; i < n; ++i) out[i] = std::log1p(in[i]);
}
#endif

// The sum of n floats in the order torch's CPU sum over a contiguous dim adds them
// (ATen SumKernel.cpp in this build: under 8 terms four interleaved partial sums, the
// remainder into the first; from 8 terms 8-lane vectors, their lanes added last), so
// that sums round as the eager env's do. Checked against torch.sum for n = 1..69.
template <typename T>  // float, or the lane vector V below (each lane summed in this order)
inline T eager_sum(const T* x, int64_t n) {
  if (n < 8) {
    T acc[4] = {T{}, T{}, T{}, T{}};
    const int64_t n4 = n / 4 * 4;
    for (int64_t i = 0; i < n; ++i) acc[i < n4 ? i % 4 : 0] += x[i];
    return ((acc[0] + acc[1]) + acc[2]) + acc[3];
  }
  const int64_t vs = n / 8, vs4 = vs / 4;
  T part[4][8] = {};
  for (int64_t i = 0; i < vs4 * 4; ++i)
    for (int64_t k = 0; k < 8; ++k) part[i % 4][k] += x[8 * i + k];
  for (int64_t i = vs4 * 4; i < vs; ++i)
    for (int64_t k = 0; k < 8; ++k) part[0][k] += x[8 * i + k];
  T acc{};
  for (int64_t i = 8 * vs; i < n; ++i) acc += x[i];
  for (int64_t k = 0; k < 8; ++k) acc += ((part[0][k] + part[1][k]) + part[2][k]) + part[3][k];
  return acc;
}

// Terms collected in index order, summed by eager_sum.
template <typename T>
struct RowSum {
  T* buf;
  int64_t n = 0;
  explicit RowSum(T* b) : buf(b) {}
  void add(T x) { buf[n++] = x; }
  T sum() const { return eager_sum(buf, n); }
};

// ---- lanes: W environments side by side, one per lane of a vector register ----------------
//
// Pass 2 of the slot runs W environments at once: every per-env scalar of the slot becomes a
// vector V (float) or I (int32) whose lane l belongs to environment n0 + l, so one vector op
// does the op for W environments, in the same order and rounding as the scalar code (lanes
// are independent; a branch on data becomes a select, a data-dependent index a compare-select
// loop over the few candidates). The inputs are transposed into tiles [feature][lane] and the
// outputs back, in 8 × 8 blocks.
// W = 16 (a 512-bit vector) where AVX-512F is there, else 8 (256-bit); -DUAVMEC_LANES=8
// builds 8 lanes anyway (cpu_kernel.load_kernel(lanes=8)). Lanes never mix, so both widths
// give the same numbers bit for bit (tests/test_env_cpu_kernel.py).
#if !defined(UAVMEC_LANES)
#if defined(__AVX512F__)
#define UAVMEC_LANES 16
#else
#define UAVMEC_LANES 8
#endif
#endif
#if UAVMEC_LANES == 16
#if !defined(__AVX512F__)
#error "16 lanes need AVX-512F"
#endif
#define UAVMEC_W16 1
#elif UAVMEC_LANES == 8
#define UAVMEC_W16 0
#else
#error "UAVMEC_LANES must be 8 or 16"
#endif
constexpr int64_t W = UAVMEC_LANES;
typedef float V __attribute__((vector_size(4 * W)));
typedef int32_t I __attribute__((vector_size(4 * W)));  // lane masks are −1 / 0

inline V vs(float x) { return V{} + x; }  // x in every lane
inline I is(int32_t x) { return I{} + x; }
inline V f01(I m) { return m ? vs(1.f) : vs(0.f); }  // a mask as 1.f / 0.f
// torch.clamp(x, -1, 1): NaN stays NaN
inline V vclamp1(V x) { return x < vs(-1.f) ? vs(-1.f) : (x > vs(1.f) ? vs(1.f) : x); }
inline V vclampf(V x, float lo, float hi) {
  return x < vs(lo) ? vs(lo) : (x > vs(hi) ? vs(hi) : x);
}
inline V vmax(V a, V b) { return a < b ? b : a; }  // std::max(a, b), lane by lane
inline V vmin(V a, V b) { return b < a ? b : a; }  // std::min(a, b)
// A Python scalar divided by a tensor: torch's Tensor.__rtruediv__ is reciprocal() * c.
inline V vrdiv(float c, V x) { return (vs(1.f) / x) * c; }
inline V tof(I x) { return __builtin_convertvector(x, V); }  // static_cast<float>, per lane
inline bool any(I m) {
  bool r = false;
  for (int64_t l = 0; l < W; ++l) r |= m[l] != 0;
  return r;
}
inline V vsqrt(V x) {  // correctly rounded, as std::sqrt
#if UAVMEC_W16
  return (V)_mm512_sqrt_ps((__m512)x);
#elif defined(__AVX2__)
  return (V)_mm256_sqrt_ps((__m256)x);
#else
  V r;
  for (int64_t l = 0; l < W; ++l) r[l] = std::sqrt(x[l]);
  return r;
#endif
}
inline V vfma(V a, V b, V c) {
#if UAVMEC_W16
  return (V)_mm512_fmadd_ps((__m512)a, (__m512)b, (__m512)c);
#elif defined(__AVX2__) && defined(__FMA__)
  return (V)_mm256_fmadd_ps((__m256)a, (__m256)b, (__m256)c);
#else
  V r;
  for (int64_t l = 0; l < W; ++l) r[l] = std::fma(a[l], b[l], c[l]);
  return r;
#endif
}
// torch.linalg.vector_norm of a 2-vector on the CPU: sqrt(fma(dy, dy, dx·dx)) in float32
// (matches it bit for bit on 99.3 % of random pairs; the rest by one ulp).
inline V vhnorm(V dx, V dy) { return vsqrt(vfma(dy, dy, dx * dx)); }

#if defined(__AVX2__)
// r[i] = row i of an 8 × 8 block of floats → r[j] = its column j
inline void transpose8(__m256* r) {
  __m256 t[8], u[8];
  for (int i = 0; i < 8; i += 2) {
    t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int i = 0; i < 8; i += 4) {
    u[i] = _mm256_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    u[i + 1] = _mm256_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    u[i + 2] = _mm256_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    u[i + 3] = _mm256_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int i = 0; i < 4; ++i) {
    r[i] = _mm256_permute2f128_ps(u[i], u[i + 4], 0x20);
    r[i + 4] = _mm256_permute2f128_ps(u[i], u[i + 4], 0x31);
  }
}
#endif

#if defined(__AVX2__)
inline __m256i first_lanes(int64_t c) {  // the first c of 8 lanes set
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int32_t>(c)),
                            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}
#endif

// tile[d][l] = src[l · D + d]: D 32-bit numbers of each of nv ≤ W environments (the rows of
// src); lanes past nv repeat the last environment, so that they compute on valid numbers
template <typename T, typename VT>  // float and V, or int32_t and I
inline void load_tile(const T* src, int64_t D, int64_t nv, VT* tile) {
  static_assert(sizeof(T) == 4 && sizeof(VT) == 4 * W, "32-bit lanes");
#if defined(__AVX2__)
  const float* rows[W];
  for (int64_t l = 0; l < W; ++l)
    rows[l] = reinterpret_cast<const float*>(src + std::min(l, nv - 1) * D);
  for (int64_t d = 0; d < D; d += 8) {
    const int64_t c = std::min<int64_t>(8, D - d);
    for (int64_t h = 0; h < W; h += 8) {  // lanes h … h + 7 (one 8 × 8 block)
      __m256 r[8];
      if (c == 8) {
        for (int64_t l = 0; l < 8; ++l) r[l] = _mm256_loadu_ps(rows[h + l] + d);
      } else {
        const __m256i mask = first_lanes(c);
        for (int64_t l = 0; l < 8; ++l) r[l] = _mm256_maskload_ps(rows[h + l] + d, mask);
      }
      transpose8(r);
      for (int64_t i = 0; i < c; ++i)
        _mm256_storeu_ps(reinterpret_cast<float*>(&tile[d + i]) + h, r[i]);
    }
  }
#else
  for (int64_t d = 0; d < D; ++d)
    for (int64_t l = 0; l < W; ++l) tile[d][l] = src[std::min(l, nv - 1) * D + d];
#endif
}

// dst[l · D + d] = tile[d][l] for the nv valid lanes
template <typename T, typename VT>
inline void store_tile(const VT* tile, int64_t D, int64_t nv, T* dst) {
  static_assert(sizeof(T) == 4 && sizeof(VT) == 4 * W, "32-bit lanes");
#if defined(__AVX2__)
  for (int64_t d = 0; d < D; d += 8) {
    const int64_t c = std::min<int64_t>(8, D - d);
    float* out = reinterpret_cast<float*>(dst) + d;
    for (int64_t h = 0; h < nv; h += 8) {  // lanes h … h + 7 (one 8 × 8 block)
      __m256 r[8];
      for (int64_t i = 0; i < 8; ++i)
        r[i] = i < c ? _mm256_loadu_ps(reinterpret_cast<const float*>(&tile[d + i]) + h)
                     : _mm256_setzero_ps();
      transpose8(r);
      const int64_t nl = std::min<int64_t>(8, nv - h);
      if (c == 8) {
        for (int64_t l = 0; l < nl; ++l) _mm256_storeu_ps(out + (h + l) * D, r[l]);
      } else {
        const __m256i mask = first_lanes(c);
        for (int64_t l = 0; l < nl; ++l) _mm256_maskstore_ps(out + (h + l) * D, mask, r[l]);
      }
    }
  }
#else
  for (int64_t l = 0; l < nv; ++l)
    for (int64_t d = 0; d < D; ++d) dst[l * D + d] = tile[d][l];
#endif
}

// Copies bytes from src to dst with non-temporal stores where dst is 32-byte aligned (the
// rest plainly): the output rows of a block's environments are one contiguous range of
// each output, written once and read back only by the next step, so streaming them past
// the caches saves reading the destination lines in first. With 16 lanes a full block's
// rows are whole cache lines (16 envs × a multiple of 4 bytes).
inline void stream_copy(void* dst, const void* src, int64_t bytes) {
  char* d = static_cast<char*>(dst);
  const char* s = static_cast<const char*>(src);
#if defined(__AVX2__)
  int64_t i = 0;
  const int64_t misalign = static_cast<int64_t>(reinterpret_cast<uintptr_t>(d) & 31);
  const int64_t head = std::min<int64_t>(bytes, (32 - misalign) & 31);
  std::copy(s, s + head, d);
  for (i = head; i + 32 <= bytes; i += 32)
    _mm256_stream_si256(reinterpret_cast<__m256i*>(d + i),
                        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + i)));
  std::copy(s + i, s + bytes, d + i);
#else
  std::copy(s, s + bytes, d);
#endif
}

// store_tile through an L1 buffer (buf, W · D 32-bit numbers), then streamed to dst
template <typename T, typename VT>
inline void stream_tile(const VT* tile, int64_t D, int64_t nv, T* dst, float* buf) {
  store_tile(tile, D, nv, reinterpret_cast<T*>(buf));
  stream_copy(dst, buf, nv * D * static_cast<int64_t>(sizeof(T)));
}

// Asks for the cache lines of [p, p + bytes): the next block's inputs are fetched while this
// block computes (without it, reading them was ≈ a fifth of a call, measured by perf)
inline void prefetch(const void* p, int64_t bytes) {
  const char* c = static_cast<const char*>(p);
  for (int64_t i = 0; i < bytes; i += 64) __builtin_prefetch(c + i, 0, 3);
}

// The int64 and bool entries go through int32 rows (tmp, nv · D of them): the rows of nv
// environments are one contiguous range, so narrowing and widening are flat loops.
inline void load_i64(const int64_t* src, int64_t D, int64_t nv, I* tile, int32_t* tmp) {
  for (int64_t i = 0; i < nv * D; ++i) tmp[i] = static_cast<int32_t>(src[i]);
  load_tile(tmp, D, nv, tile);
}
inline void load_mask(const bool* src, int64_t D, int64_t nv, I* tile, int32_t* tmp) {
  for (int64_t i = 0; i < nv * D; ++i) tmp[i] = src[i] ? -1 : 0;
  load_tile(tmp, D, nv, tile);
}
inline void store_i64(const I* tile, int64_t D, int64_t nv, int64_t* dst, int32_t* tmp) {
  store_tile(tile, D, nv, tmp);
  for (int64_t i = 0; i < nv * D; ++i) dst[i] = tmp[i];
}
// store_i64 through an L1 buffer (buf, room for nv · D int64s), then streamed to dst
inline void stream_i64(const I* tile, int64_t D, int64_t nv, int64_t* dst, int32_t* tmp,
                       float* buf) {
  int64_t* wide = reinterpret_cast<int64_t*>(buf);
  store_i64(tile, D, nv, wide, tmp);
  stream_copy(dst, wide, nv * D * static_cast<int64_t>(sizeof(int64_t)));
}
inline void store_mask(const I* tile, int64_t D, int64_t nv, bool* dst, int32_t* tmp) {
  store_tile(tile, D, nv, tmp);
  for (int64_t i = 0; i < nv * D; ++i) dst[i] = tmp[i] != 0;
}

// float32 → float16 bits, rounded to nearest even as torch's .to(torch.float16) rounds
// (F16C's vcvtps2ph in its vectorised copy, c10::Half in its scalar tail: the same IEEE
// rounding); n floats
inline void to_half(const float* in, uint16_t* out, int64_t n) {
  int64_t i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16)
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i),
                        _mm512_cvtps_ph(_mm512_loadu_ps(in + i),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
#elif defined(__F16C__)
  for (; i + 8 <= n; i += 8)
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i),
                     _mm256_cvtps_ph(_mm256_loadu_ps(in + i), _MM_FROUND_TO_NEAREST_INT));
#endif
  for (; i < n; ++i) out[i] = c10::Half(in[i]).x;
}

// float32 → bfloat16 bits as c10::BFloat16 rounds (round_to_nearest_even: NaN → 0x7FC0,
// else the upper half of bits + 0x7FFF + its lowest bit); n floats
inline void to_bfloat16(const float* in, uint16_t* out, int64_t n) {
  typedef uint32_t U __attribute__((vector_size(4 * W)));
  typedef uint16_t H __attribute__((vector_size(2 * W)));
  int64_t i = 0;
  for (; i + W <= n; i += W) {
    V x;
    std::memcpy(&x, in + i, sizeof(V));
    U u;
    std::memcpy(&u, &x, sizeof(U));
    const U r = (u + (((u >> 16) & 1u) + 0x7FFFu)) >> 16;
    const U nan = (U)(x != x);  // all ones where NaN
    const U b = (nan & 0x7FC0u) | (~nan & r);
    const H h = __builtin_convertvector(b, H);  // the low 16 bits of each lane
    std::memcpy(out + i, &h, sizeof(H));
  }
  for (; i < n; ++i) out[i] = c10::BFloat16(in[i]).x;
}

// Per-thread tiles of one block of W environments, [feature][lane].
struct Lanes {
  // inputs (as in the state, actions and randomness; the new positions from pass 1)
  std::vector<V> move, px, py, x, y;  // pass 1
  std::vector<V> oxy, nxy, vel, dist2, dxy, rem_in, ew_in, data, cyc, ua, bsa, fade_u, task_u;
  std::vector<I> t, stage, entry_slot, owner, gen, upg, delg, blocked;
  // intermediates and outputs
  std::vector<V> arg, lg, fade, dist1, rate1, best, masked, gain2, interf, power2, bits2, cap,
      sums, rem, ew, odata, ocyc, au, ab, b1, b2, b3, aoi_o, stage0, upload, pos_o, uobs, bobs,
      st, ru, rb, own_sum, count;
  std::vector<I> eligible, bu, has, hop1, served1, holders, busy3, alloc, server, key,
      key_order, ostage, oowner, oentry, ogen, oup, odel, dlv, next_slot, truncated;
  std::vector<int32_t> tmp;  // int32 rows of the int64 and bool entries
  std::vector<float> rows;   // the rows of W environments of an output, before streaming
  std::vector<uint16_t> half_rows;  // the same rounded to float16 / bfloat16
  int64_t sum_len;
  explicit Lanes(const Params& p) {
    const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1, ML = M * L;
    const int64_t OU = 8 * K + 2 * M + 5, OB = K + 2 * M * L + 3 * M + 1;
    const int64_t S = K * (9 + M) + 7 * M + 2 * M * L + 1;
    for (auto* v : {&move, &oxy, &nxy, &vel, &pos_o}) v->resize(2 * M);
    for (auto* v : {&px, &py, &x, &y}) v->resize(M);
    for (auto* v : {&dist2, &bits2, &b1, &b2, &b3, &ru, &own_sum, &count}) v->resize(M);
    for (auto* v : {&rem_in, &ew_in, &data, &cyc, &best, &rem, &ew, &odata, &ocyc, &au, &ab,
                    &aoi_o, &stage0, &upload})
      v->resize(K);
    for (auto* v : {&dxy, &task_u}) v->resize(2 * K);
    for (auto* v : {&fade_u, &fade, &masked, &gain2, &interf, &power2}) v->resize(ML);
    for (auto* v : {&dist1, &rate1}) v->resize(M * K);
    ua.resize(M * A); bsa.resize(ML + M); cap.resize(4 * M); rb.resize(1);
    arg.resize(std::max(M * K, 2 * ML)); lg.resize(arg.size());
    sum_len = std::max({K, M, L});
    sums.resize(3 * sum_len);
    uobs.resize(M * OU); bobs.resize(OB); st.resize(S);
    for (auto* v : {&t, &next_slot, &truncated}) v->resize(1);
    for (auto* v : {&stage, &entry_slot, &owner, &gen, &upg, &delg, &bu, &has, &hop1, &served1,
                    &server, &key, &key_order, &ostage, &oowner, &oentry, &ogen, &oup, &odel,
                    &dlv})
      v->resize(K);
    for (auto* v : {&blocked, &holders, &busy3}) v->resize(M);
    eligible.resize(M * K); alloc.resize(ML);
    tmp.resize(W * std::max({K, M, ML}));
    rows.resize(W * std::max({M * OU, OB, S}));
    if (p.obs_code != 0) half_rows.resize(rows.size());
  }
};

// Pointers to one call's tensors (batch-first, contiguous), indexed per environment.
struct Io {
  // state in
  const int64_t *t, *stage, *entry_slot, *owner, *gen_slot, *upload_gen, *deliver_gen;
  const float *uav_xy, *dev_xy, *remaining, *entry_work, *data_bits, *cycles;
  const float *uav_a, *bs_a, *fade_u, *task_u;
  // state out
  int64_t *o_t, *o_stage, *o_entry_slot, *o_owner, *o_gen_slot, *o_upload_gen,
      *o_deliver_gen;
  float *o_uav_xy, *o_uav_vel, *o_remaining, *o_entry_work, *o_data_bits, *o_cycles,
      *o_gain2, *o_interf;
  // info and flat out
  bool *delivered, *collisions, *hop2_alloc, *truncated;
  int64_t* hop1_uav;
  float *hop2_power, *hop2_bits, *b1, *b2, *b3, *aoi_uav, *aoi_bs, *r_uav, *r_bs;
  void *uav_obs, *bs_obs, *state;  // float32, or float16 / bfloat16 bits (Params::obs_code)
  // the UAV–BS distances [N, M]: squared by move_uavs (pass 1), square-rooted by torch
  // between the two passes (eager's torch.sqrt, see slot()), read by pass 2
  float* hop2_dist;
};

// Pass 1 of the slot (slot() runs it for every block of environments, then at::sqrt_ on the
// UAV–BS distances, then block_envs for every block): step 1, moving the UAVs (SPEC §9 step 1,
// physics.move_uavs), from the clamped move entries of the actions; writes positions,
// velocities, collisions and the squared UAV–BS distances.
void move_uavs(const Params& p, const Io& io, int64_t n0, int64_t nv, Lanes& w) {
  const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1;
  V *mv = w.move.data(), *oxy = w.oxy.data();
  for (int64_t l = 0; l < W; ++l) {  // the two move entries of each UAV's action
    const float* ua = io.uav_a + (n0 + std::min(l, nv - 1)) * M * A;
    for (int64_t m = 0; m < M; ++m) { mv[2 * m][l] = ua[m * A]; mv[2 * m + 1][l] = ua[m * A + 1]; }
  }
  load_tile(io.uav_xy + n0 * 2 * M, 2 * M, nv, oxy);
  V *px = w.px.data(), *py = w.py.data(), *x = w.x.data(), *y = w.y.data();
  I* blocked = w.blocked.data();
  for (int64_t m = 0; m < M; ++m) {
    const V dx = vclamp1(mv[2 * m]) * p.max_step, dy = vclamp1(mv[2 * m + 1]) * p.max_step;
    const V len = vhnorm(dx, dy);
    const V scale = len > vs(p.max_step) ? vrdiv(p.max_step, vmax(len, vs(p.tiny_len))) : vs(1.f);
    px[m] = vclampf(oxy[2 * m] + dx * scale, 0.f, p.area);
    py[m] = vclampf(oxy[2 * m + 1] + dy * scale, 0.f, p.area);
    x[m] = px[m]; y[m] = py[m]; blocked[m] = is(0);
  }
  for (int64_t round = 0; round < M; ++round) {
    I changed = is(0);
    for (int64_t m = 0; m < M; ++m) {
      I close = is(0);
      for (int64_t j = 0; j < M; ++j)
        if (j != m) close |= vhnorm(x[m] - x[j], y[m] - y[j]) < vs(p.min_sep);
      changed |= close & ~blocked[m];
      blocked[m] |= close;
    }
    if (!any(changed)) break;  // the same positions every later round
    for (int64_t m = 0; m < M; ++m) {
      x[m] = blocked[m] ? oxy[2 * m] : px[m];
      y[m] = blocked[m] ? oxy[2 * m + 1] : py[m];
    }
  }
  V *nxy = w.nxy.data(), *vel = w.vel.data(), *d2 = w.dist2.data();
  for (int64_t m = 0; m < M; ++m) {
    nxy[2 * m] = x[m]; nxy[2 * m + 1] = y[m];
    vel[2 * m] = (x[m] - oxy[2 * m]) / p.max_step;
    vel[2 * m + 1] = (y[m] - oxy[2 * m + 1]) / p.max_step;
    // physics.uav_bs_distance before its torch.sqrt: ((xy − bs)²).sum(−1) + Δh²
    const V ex = x[m] - p.bs_x, ey = y[m] - p.bs_y;
    d2[m] = (ex * ex + ey * ey) + p.dz2;
  }
  store_tile(nxy, 2 * M, nv, io.o_uav_xy + n0 * 2 * M);
  store_tile(vel, 2 * M, nv, io.o_uav_vel + n0 * 2 * M);
  store_mask(blocked, M, nv, io.collisions + n0 * M, w.tmp.data());
  store_tile(d2, M, nv, io.hop2_dist + n0 * M);
}

// An observation tile of D features (the UAVs', the BS's or the state) to rows n0 … of dst,
// streamed: float32 as computed, or rounded once to float16 / bfloat16 (obs_dtype; the eager
// env computes float32 and casts, so the bits are the same)
inline void stream_obs(const V* tile, int64_t D, int64_t nv, void* dst, int64_t n0,
                       int64_t code, Lanes& w) {
  if (code == 0) {
    stream_tile(tile, D, nv, static_cast<float*>(dst) + n0 * D, w.rows.data());
    return;
  }
  store_tile(tile, D, nv, w.rows.data());
  uint16_t* half = w.half_rows.data();
  if (code == 1) to_half(w.rows.data(), half, nv * D);
  else to_bfloat16(w.rows.data(), half, nv * D);
  stream_copy(static_cast<uint16_t*>(dst) + n0 * D, half,
              nv * D * static_cast<int64_t>(sizeof(uint16_t)));
}

// Pass 2 of the slot, the rest of it after move_uavs, for the nv ≤ W environments n0 … n0 + nv − 1
// at once (one per lane): reads back the positions, velocities and collisions that pass 1
// wrote and the UAV–BS distances torch square-rooted.
void block_envs(const Params& p, const Io& io, int64_t n0, int64_t nv, Lanes& w) {
  const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1, AB = M * L + M, ML = M * L;
  const int64_t OU = 8 * K + 2 * M + 5, OB = K + 2 * M * L + 3 * M + 1;
  const int64_t S = K * (9 + M) + 7 * M + 2 * M * L + 1;
  const V low = vs(std::numeric_limits<float>::lowest());  // torch.finfo(float32).min
  const V v0 = vs(0.f), v1 = vs(1.f);
  const I i0 = is(0), im1 = is(-1);

  {  // the next block's inputs (a prefetch past the last environment is harmless)
    const int64_t n1 = n0 + W, f4 = sizeof(float), i8 = sizeof(int64_t);
    for (const float* x : {io.remaining, io.entry_work, io.data_bits, io.cycles})
      prefetch(x + n1 * K, W * K * f4);
    for (const int64_t* x : {io.stage, io.entry_slot, io.owner, io.gen_slot, io.upload_gen,
                             io.deliver_gen})
      prefetch(x + n1 * K, W * K * i8);
    prefetch(io.uav_a + n1 * M * A, W * M * A * f4);
    prefetch(io.bs_a + n1 * AB, W * AB * f4);
    prefetch(io.fade_u + n1 * ML, W * ML * f4);
    prefetch(io.task_u + n1 * 2 * K, W * 2 * K * f4);
    prefetch(io.dev_xy + n1 * 2 * K, W * 2 * K * f4);
  }
  load_i64(io.t + n0, 1, nv, w.t.data(), w.tmp.data());
  load_tile(io.o_uav_xy + n0 * 2 * M, 2 * M, nv, w.nxy.data());  // what pass 1 wrote
  load_tile(io.o_uav_vel + n0 * 2 * M, 2 * M, nv, w.vel.data());
  load_mask(io.collisions + n0 * M, M, nv, w.blocked.data(), w.tmp.data());
  load_tile(io.hop2_dist + n0 * M, M, nv, w.dist2.data());
  load_tile(io.dev_xy + n0 * 2 * K, 2 * K, nv, w.dxy.data());
  load_tile(io.remaining + n0 * K, K, nv, w.rem_in.data());
  load_tile(io.entry_work + n0 * K, K, nv, w.ew_in.data());
  load_tile(io.data_bits + n0 * K, K, nv, w.data.data());
  load_tile(io.cycles + n0 * K, K, nv, w.cyc.data());
  load_tile(io.uav_a + n0 * M * A, M * A, nv, w.ua.data());
  load_tile(io.bs_a + n0 * AB, AB, nv, w.bsa.data());
  load_tile(io.fade_u + n0 * ML, ML, nv, w.fade_u.data());
  load_tile(io.task_u + n0 * 2 * K, 2 * K, nv, w.task_u.data());
  load_i64(io.stage + n0 * K, K, nv, w.stage.data(), w.tmp.data());
  load_i64(io.entry_slot + n0 * K, K, nv, w.entry_slot.data(), w.tmp.data());
  load_i64(io.owner + n0 * K, K, nv, w.owner.data(), w.tmp.data());
  load_i64(io.gen_slot + n0 * K, K, nv, w.gen.data(), w.tmp.data());
  load_i64(io.upload_gen + n0 * K, K, nv, w.upg.data(), w.tmp.data());
  load_i64(io.deliver_gen + n0 * K, K, nv, w.delg.data(), w.tmp.data());
  V* ua = w.ua.data();
  for (int64_t j = 0; j < M * A; ++j) ua[j] = vclamp1(ua[j]);
  const V *nxy = w.nxy.data(), *dxy = w.dxy.data(), *rem_in = w.rem_in.data();
  const I *stage = w.stage.data(), *owner = w.owner.data();

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 1
  return;
#endif
  // 2. hop-1 rates, coverage, eligibility and the greedy matching (SPEC §4)
  V* dist1 = w.dist1.data();
  I* eligible = w.eligible.data();
  for (int64_t m = 0; m < M; ++m) {
    for (int64_t k = 0; k < K; ++k) {
      const V ex = nxy[2 * m] - dxy[2 * k], ey = nxy[2 * m + 1] - dxy[2 * k + 1];
      const V g = vrdiv(p.beta0, vs(p.alt2) + (ex * ex + ey * ey));
      w.arg[m * K + k] = v1 + vs(p.dev_power) * g / p.noise;
      dist1[m * K + k] = vhnorm(ex, ey);
      const I lock_ok = (owner[k] < i0) | (owner[k] == is(static_cast<int32_t>(m)));
      eligible[m * K + k] = (stage[k] == is(STAGE_UPLOAD)) & (dist1[m * K + k] <= vs(p.coverage)) &
                            lock_ok;
    }
  }
  log2_n(reinterpret_cast<float*>(w.arg.data()), reinterpret_cast<float*>(w.lg.data()),
         M * K * W);
  V* rate1 = w.rate1.data();
  for (int64_t j = 0; j < M * K; ++j) rate1[j] = vs(p.hop1_bw) * w.lg[j] * p.slot;
  I *has = w.has.data(), *bu = w.bu.data(), *hop1 = w.hop1.data(), *served1 = w.served1.data();
  V* best = w.best.data();
  for (int64_t k = 0; k < K; ++k) {  // each device's best eligible UAV (first maximum)
    V b = eligible[k] ? ua[2 + k] : low;
    I u = i0, h = eligible[k];
    for (int64_t m = 1; m < M; ++m) {
      const I e = eligible[m * K + k];
      const V v = e ? ua[m * A + 2 + k] : low;
      h |= e;
      const I gt = v > b;
      b = gt ? v : b;
      u = gt ? is(static_cast<int32_t>(m)) : u;
    }
    best[k] = b; bu[k] = u; has[k] = h;
  }
  // rank in the order (−score, m, k) among the devices with an eligible pair; needed only
  // where more than F devices have one
  I n_pairs = i0;
  for (int64_t k = 0; k < K; ++k) n_pairs -= has[k];
  const I need = n_pairs > is(static_cast<int32_t>(p.F));
  const bool any_need = any(need);
  for (int64_t k = 0; k < K; ++k) {
    I rank = i0;
    if (any_need) {
      const V sk = best[k];
      const I mk = bu[k];
      for (int64_t j = 0; j < K; ++j) {
        const V sj = best[j];
        const I mj = bu[j];
        const I tie_k = j < k ? im1 : i0;
        rank -= has[j] & ((sj > sk) | ((sj == sk) & ((mj < mk) | ((mj == mk) & tie_k))));
      }
      rank &= need;
    }
    hop1[k] = (has[k] & (rank < is(static_cast<int32_t>(p.F)))) ? bu[k] : im1;
    served1[k] = hop1[k] >= i0;
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 2
  return;
#endif
  // 3. hop-2 allocation, fading, power split, SIC interference and rates (SPEC §6)
  I *holders = w.holders.data(), *busy3 = w.busy3.data(), *alloc = w.alloc.data();
  for (int64_t m = 0; m < M; ++m) { holders[m] = i0; busy3[m] = i0; }
  for (int64_t k = 0; k < K; ++k) {
    const I fwd = stage[k] == is(STAGE_FORWARD), bsc = stage[k] == is(STAGE_BS_COMPUTE);
    for (int64_t m = 0; m < M; ++m) {
      const I mine = owner[k] == is(static_cast<int32_t>(m));
      holders[m] |= mine & fwd;
      busy3[m] |= mine & bsc;
    }
  }
  V* masked = w.masked.data();
  for (int64_t m = 0; m < M; ++m)
    for (int64_t l = 0; l < L; ++l)
      masked[m * L + l] = holders[m] ? vclamp1(w.bsa[m * L + l]) : low;
  for (int64_t m = 0; m < M; ++m) {
    for (int64_t l = 0; l < L; ++l) {
      const V sm = masked[m * L + l];
      I rank = i0;
      for (int64_t j = 0; j < M; ++j) {
        const V sj = masked[j * L + l];
        rank -= (sj > sm) | ((sj == sm) & (j < m ? im1 : i0));
      }
      alloc[m * L + l] = holders[m] & (rank < is(static_cast<int32_t>(p.noma_users)));
    }
  }
  V *gain2 = w.gain2.data(), *interf = w.interf.data(), *power2 = w.power2.data();
  V* fade = w.fade.data();  // X = −log1p(−U) ~ Exp(1), or 1 without fading
  if (p.fading) {
    for (int64_t j = 0; j < ML; ++j) w.arg[j] = -w.fade_u[j];
    log1p_n(reinterpret_cast<float*>(w.arg.data()), reinterpret_cast<float*>(fade), ML * W);
    for (int64_t j = 0; j < ML; ++j) fade[j] = -fade[j];
  } else {
    for (int64_t j = 0; j < ML; ++j) fade[j] = v1;
  }
  for (int64_t m = 0; m < M; ++m) {
    const V d = w.dist2[m];  // square-rooted by torch (slot())
    const V total = (ua[m * A + 2 + K] + 1.f) / 2.f * p.uav_power;
    RowSum<V> w_sum(w.sums.data());
    V n_alloc = v0;
    for (int64_t l = 0; l < L; ++l) {
      gain2[m * L + l] = vrdiv(p.beta0, d * d) * fade[m * L + l];
      const I a = alloc[m * L + l];
      w_sum.add(a ? (ua[m * A + 3 + K + l] + 1.f) / 2.f : v0);
      n_alloc += f01(a);
    }
    const V ws = w_sum.sum();
    for (int64_t l = 0; l < L; ++l) {
      const I a = alloc[m * L + l];
      const V wt = a ? (ua[m * A + 3 + K + l] + 1.f) / 2.f : v0;
      const V equal = f01(a) / vmax(n_alloc, v1);
      const V share = ws > v0 ? wt / vmax(ws, vs(p.tiny_sum)) : equal;
      power2[m * L + l] = total * share;
    }
  }
  for (int64_t l = 0; l < L; ++l) {
    for (int64_t m = 0; m < M; ++m) {
      const V gm = gain2[m * L + l];
      V acc = v0;
      for (int64_t j = 0; j < M; ++j) {
        const V gj = gain2[j * L + l];
        const I weaker = j > m ? (gj < gm) | (gj == gm) : gj < gm;
        const V received = alloc[j * L + l] ? gj * power2[j * L + l] : v0;
        acc += weaker ? received : v0;
      }
      interf[m * L + l] = acc;
    }
  }
  for (int64_t j = 0; j < ML; ++j) {
    const V signal = alloc[j] ? gain2[j] * power2[j] : v0;
    w.arg[j] = v1 + signal / (interf[j] + p.noise);
  }
  log2_n(reinterpret_cast<float*>(w.arg.data()), reinterpret_cast<float*>(w.lg.data()), ML * W);
  V* bits2 = w.bits2.data();
  for (int64_t m = 0; m < M; ++m) {
    RowSum<V> acc(w.sums.data());
    for (int64_t l = 0; l < L; ++l) acc.add(vs(p.hop2_bw) * w.lg[m * L + l] * p.slot);
    bits2[m] = acc.sum();
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 3
  return;
#endif
  // 4. every stage serves its queue as it stood at the start of the slot (SPEC §3, §5, §7)
  V* cap = w.cap.data();  // [m · 4 + stage]
  {
    RowSum<V> total_sum(w.sums.data());
    V n_busy = v0;
    for (int64_t m = 0; m < M; ++m) {
      const V bw = (vclamp1(w.bsa[ML + m]) + 1.f) / 2.f;
      total_sum.add(busy3[m] ? bw : v0);
      n_busy += f01(busy3[m]);
    }
    const V total = total_sum.sum();
    for (int64_t m = 0; m < M; ++m) {
      const V bw = busy3[m] ? (vclamp1(w.bsa[ML + m]) + 1.f) / 2.f : v0;
      const V equal = f01(busy3[m]) / vmax(n_busy, v1);
      const V share = total > v0 ? bw / vmax(total, vs(p.tiny_sum)) : equal;
      const V cpu_frac = (ua[m * A + 3 + K + L] + 1.f) / 2.f;
      cap[m * 4 + 0] = v0;
      cap[m * 4 + 1] = p.uav_compute ? cpu_frac * p.uav_cpu * p.slot : v0;
      cap[m * 4 + 2] = bits2[m];
      cap[m * 4 + 3] = share * p.bs_cpu * p.slot;
    }
  }
  I *server = w.server.data(), *key = w.key.data(), *key_order = w.key_order.data();
  for (int64_t k = 0; k < K; ++k) {
    const I queued = (stage[k] != is(STAGE_UPLOAD)) & (owner[k] >= i0);
    server[k] = queued ? owner[k] * 4 + stage[k] : im1;
    key[k] = w.entry_slot[k] * static_cast<int32_t>(K) + static_cast<int32_t>(k);
  }
  // FIFO order within a server: entry slot, ties by device index (the key above), as the
  // rank of each task's key among all keys
  for (int64_t k = 0; k < K; ++k) {
    I r = i0;
    for (int64_t j = 0; j < K; ++j) r -= key[j] < key[k];
    key_order[k] = r;
  }
  V* rem = w.rem.data();
  for (int64_t k = 0; k < K; ++k) {
    V r1 = v0;  // hop 1: the rate to the matched UAV, at most what is left
    for (int64_t m = 0; m < M; ++m) r1 = hop1[k] == is(static_cast<int32_t>(m)) ? rate1[m * K + k] : r1;
    const V up = vmin(r1, rem_in[k]);
    const I sk = server[k], ok = key_order[k];  // queued: the server's capacity left
    V ahead = v0;
    for (int64_t j = 0; j < K; ++j) {
      const I before = (server[j] == sk) & (key_order[j] < ok);
      ahead += before ? rem_in[j] : v0;
    }
    V c = v0;
    for (int64_t s = 0; s < 4 * M; ++s) c = sk == is(static_cast<int32_t>(s)) ? cap[s] : c;
    const V queue = vmin(vmax(c - ahead, v0), rem_in[k]);
    const V served = served1[k] ? up : (sk >= i0 ? queue : v0);
    rem[k] = rem_in[k] - served;
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 4
  return;
#endif
  // 5. transitions at the slot boundary (SPEC §3, §9)
  const I next_slot = w.t[0] + 1;
  w.next_slot[0] = next_slot;
  const I after_upload = is(p.uav_compute ? STAGE_UAV_COMPUTE : STAGE_FORWARD);
  I *ostage = w.ostage.data(), *oowner = w.oowner.data(), *dlv = w.dlv.data();
  V *ew = w.ew.data(), *odata = w.odata.data();
  for (int64_t k = 0; k < K; ++k) {
    const I sg = stage[k];
    const I fin = rem[k] <= vs(p.finish_tol) * w.ew_in[k];
    const I uploaded = fin & (sg == is(STAGE_UPLOAD));
    const I delivered = fin & (sg == is(STAGE_BS_COMPUTE));
    const I nstage = sg == is(STAGE_UPLOAD) ? after_upload : sg + 1;
    const V D = w.data[k], C = w.cyc[k];
    const V work2 = p.uav_compute ? vs(p.one_minus_lam) * D + vs(p.mu_lam) * D : D;
    const V work3 = p.uav_compute ? vs(p.one_minus_lam) * C : C;
    const V next_work = nstage == is(1) ? vs(p.lam) * C
                        : nstage == is(2) ? work2 : (nstage >= is(3) ? work3 : D);
    const I st = fin ? nstage : sg;
    const V e = fin ? next_work : w.ew_in[k];
    const V r = fin ? next_work : rem[k];
    w.oentry[k] = fin ? next_slot : w.entry_slot[k];
    w.oup[k] = uploaded ? w.gen[k] : w.upg[k];
    w.odel[k] = delivered ? w.gen[k] : w.delg[k];
    const V new_data = vs(p.data_lo) + vs(p.data_span) * w.task_u[2 * k];
    const V new_cyc = vs(p.cyc_lo) + vs(p.cyc_span) * w.task_u[2 * k + 1];
    const I own = served1[k] ? hop1[k] : owner[k];
    ostage[k] = delivered ? i0 : st;
    rem[k] = delivered ? new_data : r;
    ew[k] = delivered ? new_data : e;
    oowner[k] = delivered ? im1 : own;
    odata[k] = delivered ? new_data : D;
    w.ocyc[k] = delivered ? new_cyc : C;
    w.ogen[k] = delivered ? next_slot : w.gen[k];
    dlv[k] = delivered;
  }
  // backlogs of the new state (observations.backlogs)
  for (int64_t m = 0; m < M; ++m) {
    RowSum<V> s1(w.sums.data()), s2(s1.buf + w.sum_len), s3(s2.buf + w.sum_len);
    for (int64_t k = 0; k < K; ++k) {
      const I mine = oowner[k] == is(static_cast<int32_t>(m));
      s1.add((mine & (ostage[k] == is(STAGE_UAV_COMPUTE))) ? rem[k] : v0);
      s2.add((mine & (ostage[k] == is(STAGE_FORWARD))) ? rem[k] : v0);
      s3.add((mine & (ostage[k] == is(STAGE_BS_COMPUTE))) ? rem[k] : v0);
    }
    w.b1[m] = s1.sum(); w.b2[m] = s2.sum(); w.b3[m] = s3.sum();
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 5
  return;
#endif
  // observations, state and rewards of the new state (observe_tensors)
  const V t_f = tof(next_slot);
  const V t_frac = t_f / p.T_f;
  V *au = w.au.data(), *ab = w.ab.data();
  for (int64_t k = 0; k < K; ++k) {
    au[k] = t_f - tof(w.oup[k]);
    ab[k] = t_f - tof(w.odel[k]);
  }
  // the UAV observations' shared entries, computed once: A^U / scale, stage-0 flags, upload
  // fractions, UAV positions / area
  V *aoi_o = w.aoi_o.data(), *stage0 = w.stage0.data(), *upload = w.upload.data();
  V* pos_o = w.pos_o.data();
  const V* vel = w.vel.data();
  for (int64_t k = 0; k < K; ++k) {
    const I s0 = ostage[k] == i0;
    aoi_o[k] = au[k] / p.aoi_scale;
    stage0[k] = f01(s0);
    upload[k] = s0 ? rem[k] / odata[k] : v0;
  }
  for (int64_t j = 0; j < 2 * M; ++j) pos_o[j] = nxy[j] / p.area;
  for (int64_t m = 0; m < M; ++m) {
    V* o = w.uobs.data() + m * OU;
    const I um = is(static_cast<int32_t>(m));
    for (int64_t k = 0; k < K; ++k) {
      o[k] = aoi_o[k];
      o[K + k] = rate1[m * K + k] / p.rate_ref;
      o[2 * K + 2 * k] = (dxy[2 * k] - nxy[2 * m]) / p.area;
      o[2 * K + 2 * k + 1] = (dxy[2 * k + 1] - nxy[2 * m + 1]) / p.area;
      o[4 * K + k] = stage0[k];
      o[5 * K + k] = f01((ostage[k] == i0) & (oowner[k] == um));
      o[6 * K + k] = upload[k];
      o[7 * K + k] = f01(dist1[m * K + k] <= vs(p.coverage));
    }
    o[8 * K] = pos_o[2 * m];
    o[8 * K + 1] = pos_o[2 * m + 1];
    o[8 * K + 2] = vel[2 * m];
    o[8 * K + 3] = vel[2 * m + 1];
    std::copy(pos_o, pos_o + 2 * M, o + 8 * K + 4);
    o[OU - 1] = t_frac;
  }
  V* bo = w.bobs.data();
  for (int64_t k = 0; k < K; ++k) bo[k] = ab[k] / p.aoi_scale;
  for (int64_t j = 0; j < ML; ++j) {
    w.arg[j] = v1 + vs(p.uav_power) * gain2[j] / p.noise;
    w.arg[ML + j] = v1 + interf[j] / p.noise;
  }
  log2_n(reinterpret_cast<float*>(w.arg.data()), reinterpret_cast<float*>(w.lg.data()),
         2 * ML * W);
  for (int64_t j = 0; j < 2 * ML; ++j) bo[K + j] = w.lg[j] / p.hop2_ref;
  for (int64_t m = 0; m < M; ++m) {
    bo[K + 2 * ML + m] = w.b1[m] / p.mean_c;
    bo[K + 2 * ML + M + m] = w.b2[m] / p.mean_d;
    bo[K + 2 * ML + 2 * M + m] = w.b3[m] / p.mean_c;
  }
  bo[OB - 1] = t_frac;
  V* st = w.st.data();
  for (int64_t k = 0; k < K; ++k) {
    st[k] = aoi_o[k];
    st[K + k] = ab[k] / p.aoi_scale;
    st[2 * K + 2 * k] = dxy[2 * k] / p.area;
    st[2 * K + 2 * k + 1] = dxy[2 * k + 1] / p.area;
    for (int32_t i = 0; i < 4; ++i) st[(4 + i) * K + k] = f01(ostage[k] == is(i));
    st[8 * K + k] = rem[k] / vmax(ew[k], vs(p.tiny_sum));
    for (int64_t m = 0; m < M; ++m)
      st[9 * K + m * K + k] = f01(oowner[k] == is(static_cast<int32_t>(m)));
  }
  {
    V* u = st + K * (9 + M);
    std::copy(pos_o, pos_o + 2 * M, u);
    std::copy(vel, vel + 2 * M, u + 2 * M);
    std::copy(bo + K, bo + OB, u + 4 * M);
  }
  // rewards (TwoHopAoIEnv.rewards)
  V all_sum = v0, bs_sum = v0;
  for (int64_t k = 0; k < K; ++k) { all_sum += au[k]; bs_sum += ab[k]; }
  const V all_mean = all_sum / static_cast<float>(K);
  V* ru = w.ru.data();
  if (p.voronoi) {
    V *own_sum = w.own_sum.data(), *count = w.count.data();
    for (int64_t m = 0; m < M; ++m) { own_sum[m] = v0; count[m] = v0; }
    for (int64_t k = 0; k < K; ++k) {
      I near = i0;
      V dmin = dist1[k];
      for (int64_t m = 1; m < M; ++m) {
        const I closer = dist1[m * K + k] < dmin;
        dmin = closer ? dist1[m * K + k] : dmin;
        near = closer ? is(static_cast<int32_t>(m)) : near;
      }
      for (int64_t m = 0; m < M; ++m) {  // += 0 leaves the other UAVs' sums as they are
        const I mine = near == is(static_cast<int32_t>(m));
        own_sum[m] += mine ? au[k] : v0;
        count[m] += f01(mine);
      }
    }
    for (int64_t m = 0; m < M; ++m) {
      const V mean = count[m] > v0 ? own_sum[m] / vmax(count[m], v1) : all_mean;
      ru[m] = vs(p.neg_reward_scale) * mean - vs(p.penalty) * f01(w.blocked[m]);
    }
  } else {
    for (int64_t m = 0; m < M; ++m)
      ru[m] = vs(p.neg_reward_scale) * all_mean - vs(p.penalty) * f01(w.blocked[m]);
  }
  w.rb[0] = vs(p.neg_reward_scale) * (bs_sum / static_cast<float>(K));
  w.truncated[0] = next_slot >= is(static_cast<int32_t>(p.T));

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 6
  return;
#endif
  // the block's outputs, back to the batch-first layout
  stream_i64(w.next_slot.data(), 1, nv, io.o_t + n0, w.tmp.data(), w.rows.data());
  stream_i64(ostage, K, nv, io.o_stage + n0 * K, w.tmp.data(), w.rows.data());
  stream_tile(rem, K, nv, io.o_remaining + n0 * K, w.rows.data());
  stream_tile(ew, K, nv, io.o_entry_work + n0 * K, w.rows.data());
  stream_i64(w.oentry.data(), K, nv, io.o_entry_slot + n0 * K, w.tmp.data(), w.rows.data());
  stream_i64(oowner, K, nv, io.o_owner + n0 * K, w.tmp.data(), w.rows.data());
  stream_tile(odata, K, nv, io.o_data_bits + n0 * K, w.rows.data());
  stream_tile(w.ocyc.data(), K, nv, io.o_cycles + n0 * K, w.rows.data());
  stream_i64(w.ogen.data(), K, nv, io.o_gen_slot + n0 * K, w.tmp.data(), w.rows.data());
  stream_i64(w.oup.data(), K, nv, io.o_upload_gen + n0 * K, w.tmp.data(), w.rows.data());
  stream_i64(w.odel.data(), K, nv, io.o_deliver_gen + n0 * K, w.tmp.data(), w.rows.data());
  stream_tile(gain2, ML, nv, io.o_gain2 + n0 * ML, w.rows.data());
  stream_tile(interf, ML, nv, io.o_interf + n0 * ML, w.rows.data());
  store_mask(dlv, K, nv, io.delivered + n0 * K, w.tmp.data());
  stream_i64(hop1, K, nv, io.hop1_uav + n0 * K, w.tmp.data(), w.rows.data());
  store_mask(alloc, ML, nv, io.hop2_alloc + n0 * ML, w.tmp.data());
  stream_tile(power2, ML, nv, io.hop2_power + n0 * ML, w.rows.data());
  stream_tile(bits2, M, nv, io.hop2_bits + n0 * M, w.rows.data());
  stream_tile(w.b1.data(), M, nv, io.b1 + n0 * M, w.rows.data());
  stream_tile(w.b2.data(), M, nv, io.b2 + n0 * M, w.rows.data());
  stream_tile(w.b3.data(), M, nv, io.b3 + n0 * M, w.rows.data());
  stream_tile(au, K, nv, io.aoi_uav + n0 * K, w.rows.data());
  stream_tile(ab, K, nv, io.aoi_bs + n0 * K, w.rows.data());
#if defined(UAVMEC_STOP) && UAVMEC_STOP == 7
  return;
#endif
  stream_obs(w.uobs.data(), M * OU, nv, io.uav_obs, n0, p.obs_code, w);
  stream_obs(bo, OB, nv, io.bs_obs, n0, p.obs_code, w);
  stream_obs(st, S, nv, io.state, n0, p.obs_code, w);
  stream_tile(ru, M, nv, io.r_uav + n0 * M, w.rows.data());
  stream_tile(w.rb.data(), 1, nv, io.r_bs + n0, w.rows.data());
  store_mask(w.truncated.data(), 1, nv, io.truncated + n0, w.tmp.data());
}

}  // namespace

// state: the 16 EnvState fields, batch-first, flattened to N environments, contiguous.
// Returns the new state's 15 computed fields (dev_xy is unchanged), then info and flat.
std::vector<torch::Tensor> slot(const std::vector<torch::Tensor>& s, const torch::Tensor& uav_a,
                                const torch::Tensor& bs_a, const torch::Tensor& fade_u,
                                const torch::Tensor& task_u, const std::vector<int64_t>& ip,
                                const std::vector<double>& fp) {
  const Params p(ip, fp);
  TORCH_CHECK(s.size() == 16, "uavmec slot kernel: 16 state fields expected");
  TORCH_CHECK(p.M <= 64, "uavmec slot kernel: at most 64 UAVs (num_uavs), got ", p.M);
  const int64_t N = s[0].size(0), M = p.M, K = p.K, L = p.L;
  for (const auto& x : s) TORCH_CHECK(x.is_contiguous() && x.device().is_cpu() && x.size(0) == N,
                                      "uavmec slot kernel: contiguous CPU [N, ...] state");
  for (const auto* x : {&uav_a, &bs_a, &fade_u, &task_u})
    TORCH_CHECK(x->is_contiguous() && x->scalar_type() == at::kFloat && x->size(0) == N,
                "uavmec slot kernel: contiguous float32 [N, ...] actions and randomness");
  const auto f32 = s[1].options(), i64 = s[0].options();
  const auto b8 = s[1].options().dtype(at::kBool);
  const auto obs = s[1].options().dtype(p.obs_code == 0   ? at::kFloat
                                        : p.obs_code == 1 ? at::kHalf
                                                          : at::kBFloat16);
  const int64_t OU = 8 * K + 2 * M + 5, OB = K + 2 * M * L + 3 * M + 1;
  const int64_t S = K * (9 + M) + 7 * M + 2 * M * L + 1;
  auto e = [](std::initializer_list<int64_t> shape, const at::TensorOptions& o) {
    return torch::empty(shape, o);
  };
  std::vector<torch::Tensor> out = {
      e({N}, i64), e({N, M, 2}, f32), e({N, M, 2}, f32),                    // t, uav_xy, uav_vel
      e({N, K}, i64), e({N, K}, f32), e({N, K}, f32), e({N, K}, i64),       // stage .. entry_slot
      e({N, K}, i64), e({N, K}, f32), e({N, K}, f32), e({N, K}, i64),       // owner .. gen_slot
      e({N, K}, i64), e({N, K}, i64), e({N, M, L}, f32), e({N, M, L}, f32), // .. interference
      e({N, K}, b8), e({N, M}, b8), e({N, K}, i64), e({N, M, L}, b8),       // delivered .. alloc
      e({N, M, L}, f32), e({N, M}, f32), e({N, M}, f32), e({N, M}, f32),    // power .. b2
      e({N, M}, f32), e({N, K}, f32), e({N, K}, f32),                       // b3, aoi_uav, aoi_bs
      e({N, M, OU}, obs), e({N, 1, OB}, obs), e({N, S}, obs),               // observations
      e({N, M, 1}, f32), e({N, 1, 1}, f32), e({N, 1}, b8)};                 // rewards, truncated
  Io io;
  io.t = s[0].data_ptr<int64_t>(); io.uav_xy = s[1].data_ptr<float>();
  io.dev_xy = s[3].data_ptr<float>(); io.stage = s[4].data_ptr<int64_t>();
  io.remaining = s[5].data_ptr<float>(); io.entry_work = s[6].data_ptr<float>();
  io.entry_slot = s[7].data_ptr<int64_t>(); io.owner = s[8].data_ptr<int64_t>();
  io.data_bits = s[9].data_ptr<float>(); io.cycles = s[10].data_ptr<float>();
  io.gen_slot = s[11].data_ptr<int64_t>(); io.upload_gen = s[12].data_ptr<int64_t>();
  io.deliver_gen = s[13].data_ptr<int64_t>();
  io.uav_a = uav_a.data_ptr<float>(); io.bs_a = bs_a.data_ptr<float>();
  io.fade_u = fade_u.data_ptr<float>(); io.task_u = task_u.data_ptr<float>();
  io.o_t = out[0].data_ptr<int64_t>(); io.o_uav_xy = out[1].data_ptr<float>();
  io.o_uav_vel = out[2].data_ptr<float>(); io.o_stage = out[3].data_ptr<int64_t>();
  io.o_remaining = out[4].data_ptr<float>(); io.o_entry_work = out[5].data_ptr<float>();
  io.o_entry_slot = out[6].data_ptr<int64_t>(); io.o_owner = out[7].data_ptr<int64_t>();
  io.o_data_bits = out[8].data_ptr<float>(); io.o_cycles = out[9].data_ptr<float>();
  io.o_gen_slot = out[10].data_ptr<int64_t>(); io.o_upload_gen = out[11].data_ptr<int64_t>();
  io.o_deliver_gen = out[12].data_ptr<int64_t>(); io.o_gain2 = out[13].data_ptr<float>();
  io.o_interf = out[14].data_ptr<float>();
  io.delivered = out[15].data_ptr<bool>(); io.collisions = out[16].data_ptr<bool>();
  io.hop1_uav = out[17].data_ptr<int64_t>(); io.hop2_alloc = out[18].data_ptr<bool>();
  io.hop2_power = out[19].data_ptr<float>(); io.hop2_bits = out[20].data_ptr<float>();
  io.b1 = out[21].data_ptr<float>(); io.b2 = out[22].data_ptr<float>();
  io.b3 = out[23].data_ptr<float>(); io.aoi_uav = out[24].data_ptr<float>();
  io.aoi_bs = out[25].data_ptr<float>(); io.uav_obs = out[26].data_ptr();
  io.bs_obs = out[27].data_ptr(); io.state = out[28].data_ptr();
  io.r_uav = out[29].data_ptr<float>(); io.r_bs = out[30].data_ptr<float>();
  io.truncated = out[31].data_ptr<bool>();
  torch::Tensor hop2_dist = e({N, M}, f32);
  io.hop2_dist = hop2_dist.data_ptr<float>();
#if !defined(UAVMEC_STOP) || UAVMEC_STOP > 0
  at::parallel_for(0, N, 256, [&](int64_t begin, int64_t end) {
    Lanes w(p);
    for (int64_t n0 = begin; n0 < end; n0 += W) move_uavs(p, io, n0, std::min(W, end - n0), w);
  });
  // eager's torch.sqrt of physics.uav_bs_distance, called as eager calls it: on an MKL
  // build it runs MKL's vsSqrt, which is correctly rounded on some CPUs and not on others
  // (≈ 15 % of float32 roots one ulp off on an AMD EPYC), so std::sqrt would round
  // differently from eager there (docs/performance.md, "The CPU kernel")
  at::sqrt_(hop2_dist);
  at::parallel_for(0, N, 256, [&](int64_t begin, int64_t end) {
    Lanes w(p);
    for (int64_t n0 = begin; n0 < end; n0 += W) block_envs(p, io, n0, std::min(W, end - n0), w);
#if defined(__AVX2__)
    _mm_sfence();  // the streamed stores are visible before the call returns
#endif
  });
#endif
  return out;
}

// The kernel's float32 → float16 / bfloat16 rounding of the observations, on any contiguous
// float32 tensor (for the tests, which hold it to torch's .to on ties, subnormals, inf, NaN)
torch::Tensor round_obs(const torch::Tensor& x, int64_t code) {
  TORCH_CHECK(x.is_contiguous() && x.scalar_type() == at::kFloat && (code == 1 || code == 2),
              "round_obs: contiguous float32 and code 1 (float16) or 2 (bfloat16)");
  auto out = torch::empty(x.sizes(), x.options().dtype(code == 1 ? at::kHalf : at::kBFloat16));
  auto* dst = reinterpret_cast<uint16_t*>(out.data_ptr());
  if (code == 1) to_half(x.data_ptr<float>(), dst, x.numel());
  else to_bfloat16(x.data_ptr<float>(), dst, x.numel());
  return out;
}

namespace uavmec {
void uniform_(torch::Tensor out, int64_t seed, int64_t offset, double low, double high);
}  // uniform_cpu.cpp

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("uniform_", &uavmec::uniform_,
        "numbers offset.. of a SplitMix64 stream as uniforms in [low, high) (uniform_cpu.cpp)");
  m.def("round_obs", &round_obs, "float32 to float16 (1) / bfloat16 (2), as the kernel rounds");
  m.def("slot", &slot, "One slot of N environments (uavmec.env.cpu_kernel)");
  m.attr("lanes") = W;  // environments per block
}
