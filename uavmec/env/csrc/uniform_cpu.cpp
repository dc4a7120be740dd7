// Uniform numbers for random actions, from a counter-based SplitMix64 stream.
//
// Number j of the stream (seed s) is the top 24 bits of SplitMix64's output j:
//   z_j = mix64(s + (j + 1) · γ),  u_j = (z_j >> 40) · 2^-24 ∈ [0, 1),  x_j = low + (high − low) · u_j
// (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014;
// the generator of Java's SplittableRandom). Each number depends on its index only, so the
// batch is split over threads and vector lanes and gives the same numbers as one serial pass
// and as the torch transcription in uavmec/env/action_sampler.py (tests/test_action_sampler.py).
// Built with the slot kernel (uavmec/env/cpu_kernel.py): -ffp-contract=off, so
// low + span · u rounds as torch's two float32 ops do.

#include <torch/extension.h>
#include <ATen/Parallel.h>

#include <cstdint>

namespace uavmec {

constexpr uint64_t kGamma = 0x9E3779B97F4A7C15ULL;

inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// out[j] = number offset + j of the stream `seed`, in [low, high); out: contiguous float32 (CPU)
void uniform_(torch::Tensor out, int64_t seed, int64_t offset, double low, double high) {
  TORCH_CHECK(out.device().is_cpu() && out.scalar_type() == at::kFloat && out.is_contiguous(),
              "uniform_: a contiguous float32 CPU tensor");
  TORCH_CHECK(offset >= 0, "uniform_: offset must be >= 0");
  float* dst = out.data_ptr<float>();
  const float lo = static_cast<float>(low), span = static_cast<float>(high - low);
  const uint64_t s = static_cast<uint64_t>(seed), first = static_cast<uint64_t>(offset) + 1;
  at::parallel_for(0, out.numel(), 1 << 16, [&](int64_t begin, int64_t end) {
    for (int64_t j = begin; j < end; ++j) {
      const uint64_t z = mix64(s + (first + static_cast<uint64_t>(j)) * kGamma);
      const float u = static_cast<float>(static_cast<int32_t>(z >> 40)) * 0x1p-24f;
      dst[j] = lo + span * u;
    }
  });
}

}  // namespace uavmec
