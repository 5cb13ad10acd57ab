#include "optikin/estimate/smoother.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <utility>

#include "optikin/core/error.h"

namespace optikin::estimate {
namespace {

// Beyond this variance (sd 0.1 rad, or 0.1 m) a value is not known: a wheel's angle before its
// first correction marker (the joint estimator's own threshold, kKnownWheelVariance).
constexpr double kUnknownVariance = 0.01;

Eigen::VectorXd Rows(const Eigen::VectorXd& v, const std::vector<int>& idx) {
  Eigen::VectorXd out(Eigen::Index(idx.size()));
  for (std::size_t a = 0; a < idx.size(); ++a) out[Eigen::Index(a)] = v[idx[a]];
  return out;
}

Eigen::MatrixXd Block(const Eigen::MatrixXd& m, const std::vector<int>& idx) {
  const Eigen::Index k = Eigen::Index(idx.size());
  Eigen::MatrixXd out(k, k);
  for (Eigen::Index a = 0; a < k; ++a)
    for (Eigen::Index b = 0; b < k; ++b) out(a, b) = m(idx[std::size_t(a)], idx[std::size_t(b)]);
  return out;
}

// Whether frame `f` carries the pair (previous, this) for the frame `before` it.
bool Tied(const SmootherFrame& before, const SmootherFrame& f) {
  if (!before.has_estimate || !f.has_estimate) return false;
  const StateEstimate& e = f.estimate;
  const Eigen::Index n = e.state.size();
  return n > 0 && before.estimate.state.size() == n && e.previous_state.size() == n &&
         e.previous_covariance.rows() == n && e.previous_cross_covariance.rows() == n &&
         e.covariance.rows() == n && e.previous_timestamp_ns == before.timestamp_ns;
}

// One step back: the smoothed (x_prev, P_prev) of the frame `before` from frame e's pair and
// its smoothed (xs, Ps). False when Cov(x) cannot be inverted (the chain is cut there).
bool StepBack(const StateEstimate& before, const StateEstimate& e, const std::vector<int>& s,
              const Eigen::VectorXd& xs, const Eigen::MatrixXd& ps, Eigen::VectorXd* xs_prev,
              Eigen::MatrixXd* ps_prev) {
  const Eigen::MatrixXd pf = Block(e.covariance, s);
  const Eigen::MatrixXd cross = Block(e.previous_cross_covariance, s);  // Cov(x_prev, x)
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(pf);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  Eigen::MatrixXd gain = ldlt.solve(cross.transpose()).transpose();
  if (!gain.allFinite()) return false;
  // A state this frame did not tie to the previous one by a checked motion
  // (StateEstimate::previous_tied: carried by the prediction, whose speed is a guess; a wheel's
  // first flow, unchecked) says nothing of the step, whatever variance the filter gave it: the
  // previous frame's value gains nothing from the later frames and keeps the filter's own
  // variance. Its value too, when the filter knew it; one the filter did not know (a wheel
  // before its first correction marker) is anyone's guess, and the smoothed one moved back by
  // the filter's step is the guess that agrees with the later frames.
  std::vector<Eigen::Index> carried;
  for (std::size_t a = 0; a < s.size(); ++a)
    if (std::size_t(s[a]) >= e.previous_tied.size() || !e.previous_tied[std::size_t(s[a])]) {
      const Eigen::Index i = Eigen::Index(a);
      carried.push_back(i);
      gain.row(i).setZero();
      gain.col(i).setZero();
      if (before.covariance(s[a], s[a]) > kUnknownVariance) gain(i, i) = 1;
    }
  // Cov(x_prev | x), the motion's own uncertainty: a difference of two large numbers when the
  // angle is unknown (sd pi) and its motion known to a milliradian, so kept symmetric and
  // positive semi-definite before the smoothed covariance is added to it.
  Eigen::MatrixXd cond = Block(e.previous_covariance, s) - gain * cross.transpose();
  for (const Eigen::Index a : carried) {
    cond.row(a).setZero();
    cond.col(a).setZero();
    cond(a, a) = before.covariance(s[std::size_t(a)], s[std::size_t(a)]);
  }
  cond = 0.5 * (cond + cond.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cond);
  const Eigen::VectorXd d = eig.eigenvalues().cwiseMax(0.0);
  cond = eig.eigenvectors() * d.asDiagonal() * eig.eigenvectors().transpose();
  *xs_prev = Rows(e.previous_state, s) + gain * (xs - Rows(e.state, s));
  for (const Eigen::Index a : carried)
    if (gain(a, a) == 0) (*xs_prev)[a] = before.state[s[std::size_t(a)]];
  *ps_prev = cond + gain * ps * gain.transpose();
  *ps_prev = 0.5 * (*ps_prev + ps_prev->transpose()).eval();
  return xs_prev->allFinite() && ps_prev->allFinite();
}

}  // namespace

void SmoothBackward(const std::vector<int>& states, std::vector<SmootherFrame>* frames) {
  if (states.empty() || frames->size() < 2) return;
  const std::size_t count = frames->size();
  std::vector<Eigen::VectorXd> xs(count);
  std::vector<Eigen::MatrixXd> ps(count);
  std::vector<bool> smoothed(count, false);  // a later frame of its chain set it
  bool checked = false;                      // `states` lie within the state vector
  for (std::size_t i = count; i-- > 1;) {
    const SmootherFrame& f = (*frames)[i];
    if (!Tied((*frames)[i - 1], f)) continue;
    if (!checked) {  // (every tied frame's state has the same size)
      for (const int s : states)
        if (s < 0 || s >= f.estimate.state.size())
          throw UsageError("smoother: state " + std::to_string(s) + " beyond the state vector");
      checked = true;
    }
    if (!smoothed[i]) {  // the end of a chain: its own estimate
      xs[i] = Rows(f.estimate.state, states);
      ps[i] = Block(f.estimate.covariance, states);
    }
    smoothed[i - 1] = StepBack((*frames)[i - 1].estimate, f.estimate, states, xs[i], ps[i],
                               &xs[i - 1], &ps[i - 1]);
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (!smoothed[i]) continue;
    StateEstimate& e = (*frames)[i].estimate;
    // Reported, a variance the filter knew does not shrink: what the later frames add is
    // mostly more of the same marker (the frames of one pass share its error, and so do the
    // flow's over a turn), which the model takes for independent evidence. The recursion above
    // keeps the smoothed covariance as it is; only what is written is floored, by a diagonal
    // scaling that keeps it positive semi-definite.
    Eigen::MatrixXd p = ps[i];
    for (Eigen::Index a = 0; a < p.rows(); ++a) {
      const double filtered = e.covariance(states[std::size_t(a)], states[std::size_t(a)]);
      if (filtered < kUnknownVariance && p(a, a) > 0 && p(a, a) < filtered) {
        const double scale = std::sqrt(filtered / p(a, a));
        p.row(a) *= scale;
        p.col(a) *= scale;
      }
    }
    for (std::size_t a = 0; a < states.size(); ++a) {
      const int r = states[a];
      e.state[r] = xs[i][Eigen::Index(a)];
      e.covariance.row(r).setZero();
      e.covariance.col(r).setZero();
    }
    for (std::size_t a = 0; a < states.size(); ++a)
      for (std::size_t b = 0; b < states.size(); ++b)
        e.covariance(states[a], states[b]) = p(Eigen::Index(a), Eigen::Index(b));
  }
}

std::vector<int> StatesToSmooth(const std::string& which, const std::vector<bool>& is_wheel) {
  std::vector<int> out;
  if (which == "none") return out;
  if (which != "wheels" && which != "all")
    throw UsageError("smoothing: expected none, wheels or all, not '" + which + "'");
  for (std::size_t s = 0; s < is_wheel.size(); ++s)
    if (which == "all" || is_wheel[s]) out.push_back(int(s));
  return out;
}

FixedLagSmoother::FixedLagSmoother(std::vector<int> states, std::size_t lag)
    : states_(std::move(states)), lag_(lag) {}

std::vector<SmootherFrame> FixedLagSmoother::Push(SmootherFrame frame) {
  if (states_.empty() || lag_ == 0) {
    std::vector<SmootherFrame> out;
    out.push_back(std::move(frame));
    return out;
  }
  buffer_.push_back(std::move(frame));
  if (buffer_.size() < 2 * lag_) return {};
  return Release(lag_);
}

std::vector<SmootherFrame> FixedLagSmoother::Flush() { return Release(buffer_.size()); }

std::vector<SmootherFrame> FixedLagSmoother::Release(std::size_t count) {
  std::vector<SmootherFrame> all(buffer_.begin(), buffer_.end());
  SmoothBackward(states_, &all);
  all.resize(count);
  buffer_.erase(buffer_.begin(), buffer_.begin() + std::ptrdiff_t(count));
  return all;
}

}  // namespace optikin::estimate
