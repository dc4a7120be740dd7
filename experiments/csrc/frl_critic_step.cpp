// An experiment (issue 8, item 1): FRL's critic step without Python or autograd.
//
// The critic step of experiments/reference_learner.py (ReferenceFRL.critic_loss and its
// backward), every MLP as stacked baddbmm layers [n, in, out] with ReLU between, and the
// backward written out: per layer gW = hᵀ·g, gb = Σ_N g, g ← (g·Wᵀ) ⊙ [h > 0]. The
// smoothing noise is passed in (drawn by the caller as the reference draws it), so the
// two compute the same numbers. Returns the three losses and the gradients, in the
// parameter order of the reference's critic optimizer (global, uav_local, bs_local; W, b
// per layer). Measured by experiments/bench_critic_step_cpp.py; not used by the package.

#include <torch/extension.h>

#include <vector>

using T = torch::Tensor;
using Vec = std::vector<T>;

namespace {

// variants, for the measurement: 1 = weight gradients from a contiguous hᵀ (an NN product
// instead of a TN one); 2 = width-1 output layers as elementwise products and sums
int g_variant = 0;

// one layer's pre-activation h·W + b ([n, N, in] -> [n, N, out])
T linear(const T& h, const T& w, const T& b) {
  if ((g_variant & 2) && w.size(2) == 1) return (h * w.transpose(1, 2)).sum(-1, true) + b;
  return at::baddbmm(b, h, w);
}

// h[0] = x, h[i + 1] = layer i's output (ReLU'd but the last)
Vec forward(const Vec& w, const Vec& b, const T& x) {
  Vec h{x};
  h.reserve(w.size() + 1);
  for (size_t i = 0; i < w.size(); ++i) {
    T y = linear(h.back(), w[i], b[i]);
    if (i + 1 < w.size()) y.relu_();
    h.push_back(std::move(y));
  }
  return h;
}

// the output alone, no activation kept (the targets)
T out_only(const Vec& w, const Vec& b, const T& x) {
  T h = x;
  for (size_t i = 0; i < w.size(); ++i) {
    h = linear(h, w[i], b[i]);
    if (i + 1 < w.size()) h.relu_();
  }
  return h;
}

// d loss / d (W, b) of every layer from g = d loss / d output; appended W0, b0, W1, b1, ...
void backward(const Vec& w, const Vec& h, T g, Vec& grads) {
  const size_t L = w.size();
  Vec gw(L), gb(L);
  for (size_t i = L; i-- > 0;) {
    const bool vec = (g_variant & 2) && w[i].size(2) == 1;
    if (vec) gw[i] = (h[i] * g).sum(1).unsqueeze(-1);
    else if (g_variant & 1) gw[i] = at::bmm(h[i].transpose(1, 2).contiguous(), g);
    else gw[i] = at::bmm(h[i].transpose(1, 2), g);
    gb[i] = g.sum(1, /*keepdim=*/true);
    if (i > 0) {
      T gin = vec ? g * w[i].transpose(1, 2) : at::bmm(g, w[i].transpose(1, 2));
      g = at::threshold_backward(gin, h[i], 0);  // ReLU's
    }
  }
  for (size_t i = 0; i < L; ++i) {
    grads.push_back(gw[i]);
    grads.push_back(gb[i]);
  }
}

T joint(const T& uav, const T& bs) {  // [M, N, A_U], [1, N, A_B] -> [N, M·A_U + A_B]
  return at::cat({uav.transpose(0, 1).flatten(1), bs[0]}, -1);
}

}  // namespace

// nets: weights and biases of uav_actor, bs_actor (targets), global, uav_local, bs_local
// (online and target); batch: obs_u, obs_b, act_u, act_b, next_obs_u, next_obs_b, r_u,
// r_b, live_u, live_b, state, next_state; noise_u [N, M, A_U], noise_b [N, 1, A_B]
std::vector<T> critic_step(const Vec& t_uav_w, const Vec& t_uav_b, const Vec& t_bs_w,
                           const Vec& t_bs_b, const Vec& g_w, const Vec& g_b,
                           const Vec& t_g_w, const Vec& t_g_b, const Vec& u_w, const Vec& u_b,
                           const Vec& t_u_w, const Vec& t_u_b, const Vec& bl_w,
                           const Vec& bl_b, const Vec& t_bl_w, const Vec& t_bl_b,
                           const Vec& batch, const T& noise_u, const T& noise_b, double gamma,
                           double policy_noise, double noise_clip) {
  at::NoGradGuard no_grad;
  const T &obs_u = batch[0], &obs_b = batch[1], &act_u = batch[2], &act_b = batch[3];
  const T &nobs_u = batch[4], &nobs_b = batch[5], &r_u = batch[6], &r_b = batch[7];
  const T &live_u = batch[8], &live_b = batch[9], &state = batch[10], &nstate = batch[11];
  // targets
  T uav_next = out_only(t_uav_w, t_uav_b, nobs_u).tanh_();
  T bs_next = out_only(t_bs_w, t_bs_b, nobs_b).tanh_();
  T nu = (noise_u * policy_noise).clamp_(-noise_clip, noise_clip);
  T nb = (noise_b * policy_noise).clamp_(-noise_clip, noise_clip);
  T smooth_u = (uav_next + nu.transpose(0, 1)).clamp_(-1.0, 1.0);
  T smooth_b = (bs_next + nb.transpose(0, 1)).clamp_(-1.0, 1.0);
  const int64_t J = g_w[0].size(0), N = state.size(0);
  T x_next = at::cat({nstate, joint(smooth_u, smooth_b)}, -1);
  T q_next = out_only(t_g_w, t_g_b, x_next.expand({J, N, x_next.size(1)}));
  T y_g = r_b[0] + gamma * live_b[0] * std::get<0>(q_next.min(0));
  T y_u = r_u + gamma * live_u * out_only(t_u_w, t_u_b, at::cat({nobs_u, uav_next}, -1));
  T y_b = r_b + gamma * live_b * out_only(t_bl_w, t_bl_b, at::cat({nobs_b, bs_next}, -1));
  // online critics: forward, losses, backward
  Vec grads;
  T x = at::cat({state, joint(act_u, act_b)}, -1);
  Vec hg = forward(g_w, g_b, x.expand({J, N, x.size(1)}));
  T dg = hg.back() - y_g;
  T loss_g = dg.square().mean({1, 2}).sum();
  backward(g_w, hg, dg.mul_(2.0 / N), grads);
  Vec hu = forward(u_w, u_b, at::cat({obs_u, act_u}, -1));
  T du = hu.back() - y_u;
  T loss_u = du.square().mean({1, 2}).sum();
  backward(u_w, hu, du.mul_(2.0 / N), grads);
  Vec hb = forward(bl_w, bl_b, at::cat({obs_b, act_b}, -1));
  T db = hb.back() - y_b;
  T loss_b = db.square().mean({1, 2}).sum();
  backward(bl_w, hb, db.mul_(2.0 / N), grads);
  grads.insert(grads.begin(), {loss_g, loss_u, loss_b});
  return grads;
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("critic_step", &critic_step, "FRL critic step: losses then gradients (no autograd)");
  m.def("set_variant", [](int v) { g_variant = v; }, "0 plain, |1 NN weight gradients, |2 "
        "width-1 layers elementwise");
}
