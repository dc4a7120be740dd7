// The fast mode's CPU slot: SPEC §3–§9 and the observations, one environment at a time.
//
// A third transcription of TwoHopAoIEnv._transition (uavmec/env/two_hop.py, the
// reference; uavmec/env/batch_last.py is the second). Each environment's state,
// actions and randomness are a few kB, so walking them one environment at a time keeps
// every intermediate in L1 and writes each output once, in the env's batch-first
// layout; the compiled tensor graphs materialise ≈ 77 full-batch intermediates per
// step instead (docs/performance.md). Same operation order as the tensor code where
// float32 rounding could differ; built with -ffp-contract=off so that no multiply-add
// is fused. Held equal to the eager env by tests/test_env_cpu_kernel.py.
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
#include <limits>
#include <vector>

// Profiling hook: built with -DUAVMEC_STOP=i (UAVMEC_KERNEL_CFLAGS, see cpu_kernel.py),
// each environment stops before step i + 1 of one_env (1: after the motion, ..., 4:
// after the service, 5: before the observations; 0: outputs allocated, nothing run),
// so that timing the builds splits a step's cost by stage (docs/performance.md). The
// outputs of such a build are garbage.

namespace {

constexpr int64_t STAGE_UPLOAD = 0, STAGE_UAV_COMPUTE = 1, STAGE_FORWARD = 2,
                  STAGE_BS_COMPUTE = 3;

// Scenario constants, in the order of uavmec.env.cpu_kernel.kernel_params.
struct Params {
  int64_t M, K, L, F, noma_users, T;
  bool fading, uav_compute, voronoi, shaping;
  float max_step, area, min_sep, coverage, alt2, beta0, dev_power, noise, hop1_bw, slot;
  float bs_x, bs_y, dz2, uav_power, hop2_bw, uav_cpu, bs_cpu, finish_tol;
  float one_minus_lam, mu_lam, lam, data_lo, data_span, cyc_lo, cyc_span;
  float aoi_scale, rate_ref, hop2_ref, mean_c, mean_d, T_f;
  float neg_reward_scale, penalty, neg_shaping_scale, shaping_gamma, tiny_len, tiny_sum;

  Params(const std::vector<int64_t>& i, const std::vector<double>& f) {
    TORCH_CHECK(i.size() == 10 && f.size() == 37, "uavmec slot kernel: bad parameter count");
    M = i[0]; K = i[1]; L = i[2]; F = i[3]; noma_users = i[4]; T = i[5];
    fading = i[6] != 0; uav_compute = i[7] != 0; voronoi = i[8] != 0; shaping = i[9] != 0;
    float* dst[] = {&max_step, &area, &min_sep, &coverage, &alt2, &beta0, &dev_power, &noise,
                    &hop1_bw, &slot, &bs_x, &bs_y, &dz2, &uav_power, &hop2_bw, &uav_cpu,
                    &bs_cpu, &finish_tol, &one_minus_lam, &mu_lam, &lam, &data_lo,
                    &data_span, &cyc_lo, &cyc_span, &aoi_scale, &rate_ref, &hop2_ref,
                    &mean_c, &mean_d, &T_f, &neg_reward_scale, &penalty, &neg_shaping_scale,
                    &shaping_gamma, &tiny_len, &tiny_sum};
    constexpr size_t n_dst = sizeof(dst) / sizeof(dst[0]);
    static_assert(n_dst == 37, "parameter list");
    for (size_t j = 0; j < n_dst; ++j) *dst[j] = static_cast<float>(f[j]);
  }
};

inline float clamp1(float x) {  // torch.clamp(x, -1, 1): NaN stays NaN
  return x < -1.f ? -1.f : (x > 1.f ? 1.f : x);
}
inline float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
// A Python scalar divided by a tensor: torch's Tensor.__rtruediv__ is reciprocal() * c.
inline float rdiv(float c, float x) { return (1.f / x) * c; }

// torch.linalg.vector_norm of a 2-vector on the CPU: sqrt(fma(dy, dy, dx·dx)) in float32
// (matches it bit for bit on 99.3 % of random pairs; the rest by one ulp).
inline float hnorm(float dx, float dy) { return std::sqrt(std::fma(dy, dy, dx * dx)); }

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
  for (int64_t i = 0; i < n; i += 8) {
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
inline float eager_sum(const float* x, int64_t n) {
  if (n < 8) {
    float acc[4] = {0.f, 0.f, 0.f, 0.f};
    const int64_t n4 = n / 4 * 4;
    for (int64_t i = 0; i < n; ++i) acc[i < n4 ? i % 4 : 0] += x[i];
    return ((acc[0] + acc[1]) + acc[2]) + acc[3];
  }
  const int64_t vs = n / 8, vs4 = vs / 4;
  float part[4][8] = {};
  for (int64_t i = 0; i < vs4 * 4; ++i)
    for (int64_t k = 0; k < 8; ++k) part[i % 4][k] += x[8 * i + k];
  for (int64_t i = vs4 * 4; i < vs; ++i)
    for (int64_t k = 0; k < 8; ++k) part[0][k] += x[8 * i + k];
  float acc = 0.f;
  for (int64_t i = 8 * vs; i < n; ++i) acc += x[i];
  for (int64_t k = 0; k < 8; ++k) acc += ((part[0][k] + part[1][k]) + part[2][k]) + part[3][k];
  return acc;
}

// Terms collected in index order, summed by eager_sum.
struct RowSum {
  float* buf;
  int64_t n = 0;
  explicit RowSum(float* b) : buf(b) {}
  void add(float x) { buf[n++] = x; }
  float sum() const { return eager_sum(buf, n); }
};

// Per-thread scratch, sized once per chunk of environments.
struct Scratch {
  std::vector<float> ua, px, py, x, y, pos, rate1, dist1, masked, best, cap, arg, lg, sums;
  int64_t sum_len;
  // int32 masks: a store through uint8_t (a char type) may alias anything, which makes
  // the compiler reload every pointer after it and stops vectorisation
  std::vector<int32_t> blocked, eligible, holders, busy3, alloc, served1, best_uav, server,
      key_order;
  std::vector<int64_t> key;
  std::vector<float> dev_x, dev_y;
  Scratch(const Params& p) {
    const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1;
    ua.resize(M * A); px.resize(M); pos.resize(2 * M); py.resize(M); x.resize(M); y.resize(M);
    rate1.resize(M * K); dist1.resize(M * K); masked.resize(M * L); best.resize(K);
    cap.resize(M * 4);
    const int64_t n_arg = std::max(M * K, 2 * M * L);
    arg.resize(n_arg); lg.resize(n_arg);
    sum_len = std::max({K, M, L});
    sums.resize(4 * sum_len);
    blocked.resize(M); eligible.resize(M * K); holders.resize(M); busy3.resize(M);
    alloc.resize(M * L); served1.resize(K);
    best_uav.resize(K); server.resize(K); key.resize(K); key_order.resize(K);
    dev_x.resize(K); dev_y.resize(K);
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
  float *hop2_power, *hop2_bits, *b1, *b2, *b3, *aoi_uav, *aoi_bs, *uav_obs, *bs_obs, *state,
      *r_uav, *r_bs;
  // the UAV–BS distances [N, M]: squared by move_uavs (pass 1), square-rooted by torch
  // between the two passes (eager's torch.sqrt, see slot()), read by pass 2
  float* hop2_dist;
};

// Pass 1 of the slot (slot() runs it for every env, then at::sqrt_ on the UAV–BS distances,
// then one_env for every env): step 1, moving the UAVs (SPEC §9 step 1, physics.move_uavs),
// from the clamped move entries of the actions; writes positions, velocities, collisions and
// the squared UAV–BS distances.
void move_uavs(const Params& p, const Io& io, int64_t n, Scratch& w) {
  const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1;
  const float* ua = io.uav_a + n * M * A;
  const float* oxy = io.uav_xy + n * M * 2;
  float* o_xy = io.o_uav_xy + n * M * 2;
  for (int64_t m = 0; m < M; ++m) {
    const float dx = clamp1(ua[m * A]) * p.max_step, dy = clamp1(ua[m * A + 1]) * p.max_step;
    const float len = hnorm(dx, dy);
    const float scale = len > p.max_step ? rdiv(p.max_step, std::max(len, p.tiny_len)) : 1.f;
    w.px[m] = clampf(oxy[2 * m] + dx * scale, 0.f, p.area);
    w.py[m] = clampf(oxy[2 * m + 1] + dy * scale, 0.f, p.area);
    w.x[m] = w.px[m]; w.y[m] = w.py[m]; w.blocked[m] = 0;
  }
  for (int64_t round = 0; round < M; ++round) {
    bool changed = false;
    for (int64_t m = 0; m < M; ++m) {
      if (w.blocked[m]) continue;
      for (int64_t j = 0; j < M; ++j) {
        if (j != m && hnorm(w.x[m] - w.x[j], w.y[m] - w.y[j]) < p.min_sep) {
          w.blocked[m] = 1; changed = true; break;
        }
      }
    }
    if (!changed) break;  // the same positions every later round
    for (int64_t m = 0; m < M; ++m) {
      w.x[m] = w.blocked[m] ? oxy[2 * m] : w.px[m];
      w.y[m] = w.blocked[m] ? oxy[2 * m + 1] : w.py[m];
    }
  }
  float* o_vel = io.o_uav_vel + n * M * 2;
  for (int64_t m = 0; m < M; ++m) {
    o_xy[2 * m] = w.x[m]; o_xy[2 * m + 1] = w.y[m];
    o_vel[2 * m] = (w.x[m] - oxy[2 * m]) / p.max_step;
    o_vel[2 * m + 1] = (w.y[m] - oxy[2 * m + 1]) / p.max_step;
    io.collisions[n * M + m] = w.blocked[m] != 0;
    // physics.uav_bs_distance before its torch.sqrt: ((xy − bs)²).sum(−1) + Δh²
    const float ex = w.x[m] - p.bs_x, ey = w.y[m] - p.bs_y;
    io.hop2_dist[n * M + m] = (ex * ex + ey * ey) + p.dz2;
  }
}

// Pass 2 of the slot, the rest of it after move_uavs: reads back the positions and collisions
// that pass 1 wrote and the UAV–BS distances torch square-rooted.
void one_env(const Params& p, const Io& io, int64_t n, Scratch& w) {
  const int64_t M = p.M, K = p.K, L = p.L, A = 2 + K + 1 + L + 1, AB = M * L + M;
  const int64_t OU = 8 * K + 2 * M + 5, OB = K + 2 * M * L + 3 * M + 1;
  const int64_t S = K * (9 + M) + 7 * M + 2 * M * L + 1;
  const float lowest = std::numeric_limits<float>::lowest();  // torch.finfo(float32).min

  const int64_t t = io.t[n];
  const float* oxy = io.uav_xy + n * M * 2;
  const float* dxy = io.dev_xy + n * K * 2;
  const int64_t* stage = io.stage + n * K;
  const int64_t* owner = io.owner + n * K;
  const int64_t* entry_slot = io.entry_slot + n * K;
  const int64_t* gen_slot = io.gen_slot + n * K;
  const float* rem_in = io.remaining + n * K;
  const float* entry_work = io.entry_work + n * K;
  const float* data_bits = io.data_bits + n * K;
  const float* cycles = io.cycles + n * K;
  const float* bsa = io.bs_a + n * AB;
  const float* fade_u = io.fade_u + n * M * L;
  const float* task_u = io.task_u + n * K * 2;
  float* ua = w.ua.data();
  for (int64_t j = 0; j < M * A; ++j) ua[j] = clamp1(io.uav_a[n * M * A + j]);

  const float* o_xy = io.o_uav_xy + n * M * 2;  // what pass 1 wrote
  const float* o_vel = io.o_uav_vel + n * M * 2;
  for (int64_t m = 0; m < M; ++m) {
    w.x[m] = o_xy[2 * m]; w.y[m] = o_xy[2 * m + 1];
    w.blocked[m] = io.collisions[n * M + m] ? 1 : 0;
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 1
  return;
#endif
  // 2. hop-1 rates, coverage, eligibility and the greedy matching (SPEC §4); loops over
  // contiguous per-device arrays, which the compiler vectorises
  float* dev_x = w.dev_x.data();
  float* dev_y = w.dev_y.data();
  for (int64_t k = 0; k < K; ++k) { dev_x[k] = dxy[2 * k]; dev_y[k] = dxy[2 * k + 1]; }
  for (int64_t m = 0; m < M; ++m) {
    const float um_x = w.x[m], um_y = w.y[m];
    float* arg = w.arg.data() + m * K;
    float* dist = w.dist1.data() + m * K;
    for (int64_t k = 0; k < K; ++k) {
      const float ex = um_x - dev_x[k], ey = um_y - dev_y[k];
      const float g = rdiv(p.beta0, p.alt2 + (ex * ex + ey * ey));
      arg[k] = 1.f + p.dev_power * g / p.noise;
      dist[k] = hnorm(ex, ey);
    }
    for (int64_t k = 0; k < K; ++k) {
      const bool lock_ok = owner[k] < 0 || owner[k] == m;
      w.eligible[m * K + k] = stage[k] == STAGE_UPLOAD && dist[k] <= p.coverage && lock_ok;
    }
  }
  log2_n(w.arg.data(), w.lg.data(), M * K);
  for (int64_t j = 0; j < M * K; ++j) w.rate1[j] = p.hop1_bw * w.lg[j] * p.slot;
  for (int64_t k = 0; k < K; ++k) {  // each device's best eligible UAV (first maximum)
    float best = w.eligible[k] ? ua[2 + k] : lowest;
    int32_t bu = 0;
    bool has = w.eligible[k];
    for (int32_t m = 1; m < static_cast<int32_t>(M); ++m) {
      const bool e = w.eligible[m * K + k];
      const float v = e ? ua[m * A + 2 + k] : lowest;
      has = has || e;
      if (v > best) { best = v; bu = m; }
    }
    w.best[k] = best; w.best_uav[k] = bu; w.served1[k] = has;  // served1: has a pair
  }
  // Rank in the order (−score, m, k). Only devices with an eligible pair can be chosen,
  // and only they can come before one (the others carry the lowest float, below every
  // clamped score), so the rank is counted among them, and skipped when at most F have one.
  int64_t* hop1 = io.hop1_uav + n * K;
  int64_t n_pairs = 0;
  for (int64_t k = 0; k < K; ++k) n_pairs += w.served1[k];
  const int32_t* has = w.served1.data();  // has a pair, until overwritten below
  const int32_t* bu32 = w.best_uav.data();
  const float* best = w.best.data();
  for (int64_t k = 0; k < K; ++k) {
    int32_t rank = 0;
    if (has[k] && n_pairs > p.F) {
      const float sk = best[k];
      const int32_t mk = bu32[k], kk = static_cast<int32_t>(k);
      for (int32_t j = 0; j < static_cast<int32_t>(K); ++j) {
        const float sj = best[j];
        const int32_t mj = bu32[j];
        rank += has[j] & ((sj > sk) | ((sj == sk) & ((mj < mk) | ((mj == mk) & (j < kk)))));
      }
    }
    hop1[k] = (has[k] && rank < p.F) ? w.best_uav[k] : -1;
  }
  for (int64_t k = 0; k < K; ++k) w.served1[k] = hop1[k] >= 0;

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 2
  return;
#endif
  // 3. hop-2 allocation, fading, power split, SIC interference and rates (SPEC §6)
  for (int64_t m = 0; m < M; ++m) { w.holders[m] = 0; w.busy3[m] = 0; }
  for (int64_t k = 0; k < K; ++k) {
    if (owner[k] >= 0 && owner[k] < M) {
      if (stage[k] == STAGE_FORWARD) w.holders[owner[k]] = 1;
      if (stage[k] == STAGE_BS_COMPUTE) w.busy3[owner[k]] = 1;
    }
  }
  for (int64_t m = 0; m < M; ++m)
    for (int64_t l = 0; l < L; ++l)
      w.masked[m * L + l] = w.holders[m] ? clamp1(bsa[m * L + l]) : lowest;
  for (int64_t m = 0; m < M; ++m) {
    for (int64_t l = 0; l < L; ++l) {
      const float sm = w.masked[m * L + l];
      int64_t rank = 0;
      for (int64_t j = 0; j < M; ++j) {
        const float sj = w.masked[j * L + l];
        rank += (sj > sm) || (sj == sm && j < m);
      }
      w.alloc[m * L + l] = w.holders[m] && rank < p.noma_users;
    }
  }
  float* gain2 = io.o_gain2 + n * M * L;
  float* interf = io.o_interf + n * M * L;
  float* power2 = io.hop2_power + n * M * L;
  float* fade = w.lg.data();  // X = −log1p(−U) ~ Exp(1), or 1 without fading
  if (p.fading) {
    for (int64_t j = 0; j < M * L; ++j) w.arg[j] = -fade_u[j];
    log1p_n(w.arg.data(), fade, M * L);
    for (int64_t j = 0; j < M * L; ++j) fade[j] = -fade[j];
  } else {
    for (int64_t j = 0; j < M * L; ++j) fade[j] = 1.f;
  }
  for (int64_t m = 0; m < M; ++m) {
    const float d = io.hop2_dist[n * M + m];  // square-rooted by torch (slot())
    const float total = (ua[m * A + 2 + K] + 1.f) / 2.f * p.uav_power;
    RowSum w_sum(w.sums.data());
    float n_alloc = 0.f;
    for (int64_t l = 0; l < L; ++l) {
      gain2[m * L + l] = rdiv(p.beta0, d * d) * fade[m * L + l];
      const bool a = w.alloc[m * L + l];
      w_sum.add(a ? (ua[m * A + 3 + K + l] + 1.f) / 2.f : 0.f);
      n_alloc += a ? 1.f : 0.f;
    }
    const float ws = w_sum.sum();
    for (int64_t l = 0; l < L; ++l) {
      const bool a = w.alloc[m * L + l];
      const float wt = a ? (ua[m * A + 3 + K + l] + 1.f) / 2.f : 0.f;
      const float equal = (a ? 1.f : 0.f) / std::max(n_alloc, 1.f);
      const float share = ws > 0.f ? wt / std::max(ws, p.tiny_sum) : equal;
      power2[m * L + l] = total * share;
      io.hop2_alloc[n * M * L + m * L + l] = a;
    }
  }
  float* bits2 = io.hop2_bits + n * M;
  for (int64_t m = 0; m < M; ++m) bits2[m] = 0.f;
  for (int64_t l = 0; l < L; ++l) {
    for (int64_t m = 0; m < M; ++m) {
      const float gm = gain2[m * L + l];
      float acc = 0.f;
      for (int64_t j = 0; j < M; ++j) {
        const float gj = gain2[j * L + l];
        const bool weaker = gj < gm || (gj == gm && j > m);
        const float received = w.alloc[j * L + l] ? gj * power2[j * L + l] : 0.f;
        acc += weaker ? received : 0.f;
      }
      interf[m * L + l] = acc;
    }
  }
  for (int64_t j = 0; j < M * L; ++j) {
    const float signal = w.alloc[j] ? gain2[j] * power2[j] : 0.f;
    w.arg[j] = 1.f + signal / (interf[j] + p.noise);
  }
  log2_n(w.arg.data(), w.lg.data(), M * L);
  for (int64_t m = 0; m < M; ++m) {
    RowSum acc(w.sums.data());
    for (int64_t l = 0; l < L; ++l) acc.add(p.hop2_bw * w.lg[m * L + l] * p.slot);
    bits2[m] = acc.sum();
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 3
  return;
#endif
  // 4. every stage serves its queue as it stood at the start of the slot (SPEC §3, §5, §7)
  {
    RowSum total_sum(w.sums.data());
    float n_busy = 0.f;
    for (int64_t m = 0; m < M; ++m) {
      const float bw = (clamp1(bsa[M * L + m]) + 1.f) / 2.f;
      total_sum.add(w.busy3[m] ? bw : 0.f);
      n_busy += w.busy3[m] ? 1.f : 0.f;
    }
    const float total = total_sum.sum();
    for (int64_t m = 0; m < M; ++m) {
      const float bw = w.busy3[m] ? (clamp1(bsa[M * L + m]) + 1.f) / 2.f : 0.f;
      const float equal = (w.busy3[m] ? 1.f : 0.f) / std::max(n_busy, 1.f);
      const float share = total > 0.f ? bw / std::max(total, p.tiny_sum) : equal;
      const float cpu_frac = (ua[m * A + 3 + K + L] + 1.f) / 2.f;
      w.cap[m * 4 + 0] = 0.f;
      w.cap[m * 4 + 1] = p.uav_compute ? cpu_frac * p.uav_cpu * p.slot : 0.f;
      w.cap[m * 4 + 2] = bits2[m];
      w.cap[m * 4 + 3] = share * p.bs_cpu * p.slot;
    }
  }
  for (int64_t k = 0; k < K; ++k) {
    const bool queued = stage[k] != STAGE_UPLOAD && owner[k] >= 0;
    w.server[k] = queued ? static_cast<int32_t>(owner[k] * 4 + stage[k]) : -1;
    w.key[k] = entry_slot[k] * K + k;
  }
  // FIFO order within a server: entry slot, ties by device index (the key above), as the
  // rank of each task's key among all keys (int32, so the loop below vectorises)
  for (int64_t k = 0; k < K; ++k) {
    int32_t r = 0;
    for (int64_t j = 0; j < K; ++j) r += w.key[j] < w.key[k];
    w.key_order[k] = r;
  }
  float* rem = io.o_remaining + n * K;
  for (int64_t k = 0; k < K; ++k) {
    float served = 0.f;
    if (w.served1[k]) {
      served = std::min(w.rate1[hop1[k] * K + k], rem_in[k]);
    } else if (w.server[k] >= 0) {  // queued
      float ahead = 0.f;
      const int32_t sk = w.server[k], ok = w.key_order[k];
      for (int64_t j = 0; j < K; ++j) {
        const int32_t before = (w.server[j] == sk) & (w.key_order[j] < ok);  // sk ≥ 0: queued
        ahead += before ? rem_in[j] : 0.f;
      }
      const float cap = w.cap[w.server[k]];
      served = std::min(std::max(cap - ahead, 0.f), rem_in[k]);
    }
    rem[k] = rem_in[k] - served;
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 4
  return;
#endif
  // 5. transitions at the slot boundary (SPEC §3, §9)
  const int64_t next_slot = t + 1;
  io.o_t[n] = next_slot;
  int64_t* o_stage = io.o_stage + n * K;
  int64_t* o_owner = io.o_owner + n * K;
  int64_t* o_entry_slot = io.o_entry_slot + n * K;
  int64_t* o_gen = io.o_gen_slot + n * K;
  int64_t* o_up = io.o_upload_gen + n * K;
  int64_t* o_del = io.o_deliver_gen + n * K;
  float* o_ew = io.o_entry_work + n * K;
  float* o_data = io.o_data_bits + n * K;
  float* o_cyc = io.o_cycles + n * K;
  bool* delivered = io.delivered + n * K;
  const int64_t after_upload = p.uav_compute ? STAGE_UAV_COMPUTE : STAGE_FORWARD;
  for (int64_t k = 0; k < K; ++k) {
    const bool fin = rem[k] <= p.finish_tol * entry_work[k];
    const bool uploaded = fin && stage[k] == STAGE_UPLOAD;
    const bool dlv = fin && stage[k] == STAGE_BS_COMPUTE;
    const int64_t nstage = stage[k] == STAGE_UPLOAD ? after_upload : stage[k] + 1;
    const float D = data_bits[k], C = cycles[k];
    float next_work;
    switch (std::min<int64_t>(nstage, 3)) {
      case 0: next_work = D; break;
      case 1: next_work = p.lam * C; break;
      case 2: next_work = p.uav_compute ? p.one_minus_lam * D + p.mu_lam * D : D; break;
      default: next_work = p.uav_compute ? p.one_minus_lam * C : C; break;
    }
    int64_t st = fin ? nstage : stage[k];
    float ew = fin ? next_work : entry_work[k];
    float r = fin ? next_work : rem[k];
    o_entry_slot[k] = fin ? next_slot : entry_slot[k];
    o_up[k] = uploaded ? gen_slot[k] : io.upload_gen[n * K + k];
    o_del[k] = dlv ? gen_slot[k] : io.deliver_gen[n * K + k];
    const float new_data = p.data_lo + p.data_span * task_u[2 * k];
    const float new_cyc = p.cyc_lo + p.cyc_span * task_u[2 * k + 1];
    const int64_t own = w.served1[k] ? hop1[k] : owner[k];
    o_stage[k] = dlv ? 0 : st;
    rem[k] = dlv ? new_data : r;
    o_ew[k] = dlv ? new_data : ew;
    o_owner[k] = dlv ? -1 : own;
    o_data[k] = dlv ? new_data : D;
    o_cyc[k] = dlv ? new_cyc : C;
    o_gen[k] = dlv ? next_slot : gen_slot[k];
    delivered[k] = dlv;
  }
  // backlogs of the new state (observations.backlogs)
  float* b1 = io.b1 + n * M;
  float* b2 = io.b2 + n * M;
  float* b3 = io.b3 + n * M;
  for (int64_t m = 0; m < M; ++m) {
    RowSum s1(w.sums.data()), s2(s1.buf + w.sum_len), s3(s2.buf + w.sum_len);
    for (int64_t k = 0; k < K; ++k) {
      const bool mine = o_owner[k] == m;
      s1.add((mine && o_stage[k] == STAGE_UAV_COMPUTE) ? rem[k] : 0.f);
      s2.add((mine && o_stage[k] == STAGE_FORWARD) ? rem[k] : 0.f);
      s3.add((mine && o_stage[k] == STAGE_BS_COMPUTE) ? rem[k] : 0.f);
    }
    b1[m] = s1.sum(); b2[m] = s2.sum(); b3[m] = s3.sum();
  }

#if defined(UAVMEC_STOP) && UAVMEC_STOP == 5
  return;
#endif
  // observations, state and rewards of the new state (observe_tensors)
  const float t_f = static_cast<float>(next_slot);
  const float t_frac = t_f / p.T_f;
  float* au = io.aoi_uav + n * K;
  float* ab = io.aoi_bs + n * K;
  for (int64_t k = 0; k < K; ++k) {
    au[k] = t_f - static_cast<float>(o_up[k]);
    ab[k] = t_f - static_cast<float>(o_del[k]);
  }
  // the UAV observations' shared entries, computed once: A^U / scale, stage-0 flags,
  // upload fractions (w.best, w.arg, w.lg are free again), UAV positions / area
  float* aoi_o = w.best.data();
  float* stage0 = w.arg.data();
  float* upload = w.lg.data();
  float* pos_o = w.pos.data();
  for (int64_t k = 0; k < K; ++k) {
    const bool s0 = o_stage[k] == 0;
    aoi_o[k] = au[k] / p.aoi_scale;
    stage0[k] = s0 ? 1.f : 0.f;
    upload[k] = s0 ? rem[k] / o_data[k] : 0.f;
  }
  for (int64_t m = 0; m < M; ++m) {
    pos_o[2 * m] = w.x[m] / p.area;
    pos_o[2 * m + 1] = w.y[m] / p.area;
  }
  for (int64_t m = 0; m < M; ++m) {
    float* o = io.uav_obs + (n * M + m) * OU;
    std::copy(aoi_o, aoi_o + K, o);
    for (int64_t k = 0; k < K; ++k) o[K + k] = w.rate1[m * K + k] / p.rate_ref;
    for (int64_t k = 0; k < K; ++k) {
      o[2 * K + 2 * k] = (dxy[2 * k] - w.x[m]) / p.area;
      o[2 * K + 2 * k + 1] = (dxy[2 * k + 1] - w.y[m]) / p.area;
    }
    std::copy(stage0, stage0 + K, o + 4 * K);
    for (int64_t k = 0; k < K; ++k) o[5 * K + k] = (o_stage[k] == 0 && o_owner[k] == m) ? 1.f : 0.f;
    std::copy(upload, upload + K, o + 6 * K);
    for (int64_t k = 0; k < K; ++k) o[7 * K + k] = w.dist1[m * K + k] <= p.coverage ? 1.f : 0.f;
    o[8 * K] = pos_o[2 * m];
    o[8 * K + 1] = pos_o[2 * m + 1];
    o[8 * K + 2] = o_vel[2 * m];
    o[8 * K + 3] = o_vel[2 * m + 1];
    std::copy(pos_o, pos_o + 2 * M, o + 8 * K + 4);
    o[OU - 1] = t_frac;
  }
  float* bo = io.bs_obs + n * OB;
  for (int64_t k = 0; k < K; ++k) bo[k] = ab[k] / p.aoi_scale;
  for (int64_t j = 0; j < M * L; ++j) {
    w.arg[j] = 1.f + p.uav_power * gain2[j] / p.noise;
    w.arg[M * L + j] = 1.f + interf[j] / p.noise;
  }
  log2_n(w.arg.data(), w.lg.data(), 2 * M * L);
  for (int64_t j = 0; j < 2 * M * L; ++j) bo[K + j] = w.lg[j] / p.hop2_ref;
  for (int64_t m = 0; m < M; ++m) {
    bo[K + 2 * M * L + m] = b1[m] / p.mean_c;
    bo[K + 2 * M * L + M + m] = b2[m] / p.mean_d;
    bo[K + 2 * M * L + 2 * M + m] = b3[m] / p.mean_c;
  }
  bo[OB - 1] = t_frac;
  float* st = io.state + n * S;
  for (int64_t k = 0; k < K; ++k) {
    st[k] = aoi_o[k];
    st[K + k] = ab[k] / p.aoi_scale;
    st[2 * K + 2 * k] = dxy[2 * k] / p.area;
    st[2 * K + 2 * k + 1] = dxy[2 * k + 1] / p.area;
    for (int64_t i = 0; i < 4; ++i) st[(4 + i) * K + k] = o_stage[k] == i ? 1.f : 0.f;
    st[8 * K + k] = rem[k] / std::max(o_ew[k], p.tiny_sum);
    for (int64_t m = 0; m < M; ++m) st[9 * K + m * K + k] = o_owner[k] == m ? 1.f : 0.f;
  }
  {
    float* u = st + K * (9 + M);
    std::copy(pos_o, pos_o + 2 * M, u);
    std::copy(o_vel, o_vel + 2 * M, u + 2 * M);
    std::copy(bo + K, bo + OB, u + 4 * M);
  }
  // rewards (TwoHopAoIEnv.rewards) and the coverage shaping (env/shaping.py)
  float all_sum = 0.f, bs_sum = 0.f;
  for (int64_t k = 0; k < K; ++k) { all_sum += au[k]; bs_sum += ab[k]; }
  const float all_mean = all_sum / static_cast<float>(K);
  float f = 0.f;
  if (p.shaping) {
    RowSum before(w.sums.data()), after(before.buf + w.sum_len);
    for (int64_t k = 0; k < K; ++k) {
      float nb = hnorm(oxy[0] - dxy[2 * k], oxy[1] - dxy[2 * k + 1]);
      float na = w.dist1[k];
      for (int64_t m = 1; m < M; ++m) {
        nb = std::min(nb, hnorm(oxy[2 * m] - dxy[2 * k], oxy[2 * m + 1] - dxy[2 * k + 1]));
        na = std::min(na, w.dist1[m * K + k]);
      }
      before.add(nb); after.add(na);
    }
    const float phi_b = p.neg_shaping_scale * (before.sum() / static_cast<float>(K)) / p.coverage;
    const float phi_a = p.neg_shaping_scale * (after.sum() / static_cast<float>(K)) / p.coverage;
    f = p.shaping_gamma * phi_a - phi_b;
  }
  float* ru = io.r_uav + n * M;
  if (p.voronoi) {
    float own_sum[64], count[64];  // M ≤ 64, checked in slot()
    for (int64_t m = 0; m < M; ++m) { own_sum[m] = 0.f; count[m] = 0.f; }
    for (int64_t k = 0; k < K; ++k) {
      int64_t near = 0;
      float dmin = w.dist1[k];
      for (int64_t m = 1; m < M; ++m)
        if (w.dist1[m * K + k] < dmin) { dmin = w.dist1[m * K + k]; near = m; }
      own_sum[near] += au[k];
      count[near] += 1.f;
    }
    for (int64_t m = 0; m < M; ++m) {
      const float mean = count[m] > 0.f ? own_sum[m] / std::max(count[m], 1.f) : all_mean;
      ru[m] = p.neg_reward_scale * mean - p.penalty * (w.blocked[m] ? 1.f : 0.f);
    }
  } else {
    for (int64_t m = 0; m < M; ++m)
      ru[m] = p.neg_reward_scale * all_mean - p.penalty * (w.blocked[m] ? 1.f : 0.f);
  }
  float rb = p.neg_reward_scale * (bs_sum / static_cast<float>(K));
  if (p.shaping) {
    for (int64_t m = 0; m < M; ++m) ru[m] = ru[m] + f;
    rb = rb + f;
  }
  io.r_bs[n] = rb;
  io.truncated[n] = next_slot >= p.T;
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
      e({N, M, OU}, f32), e({N, 1, OB}, f32), e({N, S}, f32),               // observations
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
  io.aoi_bs = out[25].data_ptr<float>(); io.uav_obs = out[26].data_ptr<float>();
  io.bs_obs = out[27].data_ptr<float>(); io.state = out[28].data_ptr<float>();
  io.r_uav = out[29].data_ptr<float>(); io.r_bs = out[30].data_ptr<float>();
  io.truncated = out[31].data_ptr<bool>();
  torch::Tensor hop2_dist = e({N, M}, f32);
  io.hop2_dist = hop2_dist.data_ptr<float>();
#if !defined(UAVMEC_STOP) || UAVMEC_STOP > 0
  at::parallel_for(0, N, 256, [&](int64_t begin, int64_t end) {
    Scratch w(p);
    for (int64_t n = begin; n < end; ++n) move_uavs(p, io, n, w);
  });
  // eager's torch.sqrt of physics.uav_bs_distance, called as eager calls it: on an MKL
  // build it runs MKL's vsSqrt, which is correctly rounded on some CPUs and not on others
  // (≈ 15 % of float32 roots one ulp off on an AMD EPYC), so std::sqrt would round
  // differently from eager there (docs/performance.md, "The CPU kernel")
  at::sqrt_(hop2_dist);
  at::parallel_for(0, N, 256, [&](int64_t begin, int64_t end) {
    Scratch w(p);
    for (int64_t n = begin; n < end; ++n) one_env(p, io, n, w);
  });
#endif
  return out;
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("slot", &slot, "One slot of N environments (uavmec.env.cpu_kernel)");
}
