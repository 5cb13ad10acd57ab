#include "optikin/estimate/joint_estimator.h"

#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>

#include "bounded_solve.h"
#include "coarse_search.h"
#include "joint_covariance.h"
#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"
#include "wheel_anchors.h"
#include "wheel_consensus.h"

namespace optikin::estimate {

using kinematics::JointType;
using kinematics::Rigid3d;
using measure::MeasurementType;

namespace {

// A wheel's angle counts as known while its variance is under (0.1 rad)^2: a marker has set it
// (docs/replay.md: the drift counts such frames).
constexpr double kKnownWheelVariance = 0.01;
// A tag corner this many sd off (its whitened innovation) makes its frame's tags robust.
constexpr double kTagOutlierSigmas = 4;

enum class Kind { kAngle, kLength, kWheel };

}  // namespace

struct JointEstimator::Impl {
  const kinematics::RoverModel& rover;
  JointOptions opt;
  std::optional<SequentialEstimator> seq;  // to start: absent when it cannot place the rover
  int n;
  std::vector<Kind> kind;
  std::vector<int> joint_of_state;
  std::vector<double> lower, upper;  // state units
  std::map<int, int> wheel_joint_of_link;

  bool have_prev = false;
  StateEstimate prev;
  Eigen::VectorXd velocity;
  std::vector<bool> velocity_known;
  bool have_carry = false;  // the last good estimate, kept across a failure
  StateEstimate carry;
  Eigen::VectorXd carry_velocity;
  TimestampNs nominal_period_ns = 0;
  WheelAnchors anchors;  // which wheels to restart from their correction marker

  Impl(const kinematics::RoverModel& r, const JointOptions& o)
      : rover(r), opt(o), n(r.num_states()), anchors(r, o) {
    try {
      seq.emplace(r);
    } catch (const UnsupportedError&) {
      // Markers the poster's method cannot intersect plane by plane (a steering joint seen only
      // through knuckles on an axle without markers of its own): start by a coarse search.
    }
    kind.assign(std::size_t(n), Kind::kAngle);
    joint_of_state.assign(std::size_t(n), -1);
    lower.assign(std::size_t(n), -HUGE_VAL);
    upper.assign(std::size_t(n), HUGE_VAL);
    for (std::size_t j = 0; j < r.joints.size(); ++j) {
      const int s = r.joint_state_index[j];
      if (s < 0) continue;
      const kinematics::Joint& joint = r.joints[j];
      const int child = r.joint_child_link[j];
      joint_of_state[std::size_t(s)] = int(j);
      if (r.links[std::size_t(child)].wheel && joint.type == JointType::kRevolute) {
        kind[std::size_t(s)] = Kind::kWheel;
        wheel_joint_of_link[child] = int(j);
      } else if (joint.type == JointType::kPrismatic) {
        kind[std::size_t(s)] = Kind::kLength;
      }
      lower[std::size_t(s)] = joint.lower - joint.zero_offset;
      upper[std::size_t(s)] = joint.upper - joint.zero_offset;
    }
    velocity = Eigen::VectorXd::Zero(n);
    velocity_known.assign(std::size_t(n), false);
  }

  // The options that depend on a joint's kind (angle, length, wheel), picked once.
  template <typename T>
  T ByKind(int s, T angle, T length, T wheel) const {
    const Kind k = kind[std::size_t(s)];
    return k == Kind::kLength ? length : k == Kind::kWheel ? wheel : angle;
  }
  double RateSigma(int s) const {
    return ByKind(s, opt.angle_rate_sigma, opt.length_rate_sigma, opt.wheel_rate_sigma);
  }
  double MaxRate(int s) const {
    return ByKind(s, opt.max_angle_rate, opt.max_length_rate, opt.max_wheel_rate);
  }
  double InitialSigma(int s) const {
    return ByKind(s, opt.initial_angle_sigma, opt.initial_length_sigma, opt.initial_wheel_sigma);
  }
  void Clamp(Eigen::VectorXd* x) const {
    for (int s = 0; s < n; ++s)
      (*x)[s] = std::clamp((*x)[s], lower[std::size_t(s)], upper[std::size_t(s)]);
  }

  // At a start, the angles the sequential geometry did not place (`placed` false) that this
  // frame's marker links move: searched for (coarse_search.h) with the wheels held.
  void CoarseStart(ceres::Problem* problem,
                   const std::map<int, std::vector<PointObservation>>& points,
                   const std::vector<bool>& placed, Eigen::VectorXd* x) const {
    KinematicsJacobian kin(rover);
    std::vector<int> todo, wheels;
    for (const auto& link_points : points)
      for (const int s : kin.link_states(link_points.first)) {
        const int j = joint_of_state[std::size_t(s)];
        if (!placed[std::size_t(s)] && kind[std::size_t(s)] == Kind::kAngle &&
            rover.joints[std::size_t(j)].type == JointType::kRevolute &&
            std::find(todo.begin(), todo.end(), s) == todo.end())
          todo.push_back(s);
      }
    std::sort(todo.begin(), todo.end());
    for (int s = 0; s < n; ++s)
      if (kind[std::size_t(s)] == Kind::kWheel) wheels.push_back(s);
    CoarseSearch(problem, x, todo, wheels, lower, upper);
  }

  // At a start, once the axles and steering are placed: each wheel with a correction marker
  // starts at the angle that puts its marker on the marker's bearing at this pose
  // (WheelAngleFromMarker), on the 2 pi branch nearest its prior; then the markers join the
  // problem.
  void StartWheelsFromMarkers(const std::vector<const measure::Measurement*>& markers,
                              const Eigen::VectorXd& var_prior, ceres::Problem* problem,
                              Eigen::VectorXd* x, FrameStatus* st) const {
    std::map<int, std::vector<PointObservation>> by_link;
    for (const measure::Measurement* m : markers) {
      const auto w = wheel_joint_of_link.find(m->link);
      const int s = rover.joint_state_index[std::size_t(w->second)];
      double best = 0;
      if (WheelAngleFromMarker(rover, *x, s, m->link, m->obs.bearing, m->p_in_link, &best)) {
        // The branch nearest the prior's mean (a carried angle after a failure), when it knows
        // the wheel to better than half a turn.
        const double prior = (*x)[s];
        if (std::sqrt(var_prior[s]) < kPi / 2)
          best += 2 * kPi * std::round((prior - best) / (2 * kPi));
        (*x)[s] = std::clamp(best, lower[std::size_t(s)], upper[std::size_t(s)]);
      }
      PointObservation o;
      if (!MakeSphereObservation(m->obs, opt.correction_robust_scale, &o)) continue;
      o.p_in_link = m->p_in_link;
      by_link[m->link].push_back(o);
      ++st->used[std::size_t(MeasurementType::kCorrectionMarker)];
    }
    auto kin = std::make_shared<KinematicsCache>(rover);
    for (auto& [link, obs] : by_link)
      problem->AddResidualBlock(
          new LinkBearingsCost(kin, rover.cam_from_mount, link, std::move(obs), {}, false), nullptr,
          x->data());
  }

  StateEstimate Estimate(const measure::FrameMeasurements& frame) {
    StateEstimate out;
    out.timestamp_ns = frame.timestamp_ns;
    FrameStatus& st = out.status;
    const TimestampNs gap = have_prev ? frame.timestamp_ns - prev.timestamp_ns : 0;
    const bool start = !have_prev || gap <= 0;
    const double dt = double(gap) * 1e-9;
    if (have_prev && gap > 0) {
      if (nominal_period_ns <= 0 || gap < nominal_period_ns) nominal_period_ns = gap;
      st.frame_dropped = gap > nominal_period_ns * 3 / 2;
    }
    st.initialised = start;

    // Parameters and the prior.
    Eigen::VectorXd x(n), x_prev(n), var_prior(n), process_sigma = Eigen::VectorXd::Zero(n);
    std::vector<int> reanchored;   // wheel states restarted from their marker (WheelAnchors)
    Eigen::VectorXd delta, sigma;  // the process: predicted motion and its sd, per state
    std::vector<int> by_others;    // wheels whose motion the other wheels set (their flow locked)
    std::vector<bool> coarse(std::size_t(n), true);          // false: to search for at a start
    std::vector<bool> marker_set(std::size_t(n), false);     // a correction marker set its start
    std::vector<const measure::Measurement*> start_markers;  // a start's, added once placed
    std::vector<double> marker_sigma(std::size_t(n), 0);     // the marker's, where one set it
    ceres::Problem::Options popts;
    popts.enable_fast_removal = false;
    popts.disable_all_safety_checks = true;  // the blocks are built here, checked by tests
    popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // CoarseSearch's, on its stack
    ceres::Problem problem(popts);
    if (start) {
      Eigen::VectorXd mean = Eigen::VectorXd::Zero(n);
      for (int s = 0; s < n; ++s) var_prior[s] = std::pow(InitialSigma(s), 2);
      if (have_carry) {
        // After a failure: the wheels' integrated angles are kept, their variance grown.
        const double gap_s = double(frame.timestamp_ns - carry.timestamp_ns) * 1e-9;
        for (int s = 0; s < n; ++s) {
          if (kind[std::size_t(s)] != Kind::kWheel) continue;
          mean[s] = carry.state[s] + carry_velocity[s] * gap_s;
          var_prior[s] = carry.covariance(s, s) + std::pow(RateSigma(s) * gap_s, 2);
        }
      }
      std::vector<bool> placed(std::size_t(n), false);
      if (seq) placed = seq->Geometry(frame, &mean);  // the poster's single-frame intersections
      Clamp(&mean);
      x = mean;
      coarse = placed;
      Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
      for (int s = 0; s < n; ++s) L(s, s) = 1 / std::sqrt(var_prior[s]);
      problem.AddResidualBlock(new GaussianPriorCost(mean, L), nullptr, x.data());
    } else {
      x_prev = prev.state;
      delta = velocity * dt;
      sigma.resize(n);
      for (int s = 0; s < n; ++s) {
        sigma[s] =
            std::max((velocity_known[std::size_t(s)] ? RateSigma(s) : MaxRate(s)) * dt, 1e-9);
        var_prior[s] = prev.covariance(s, s) + sigma[s] * sigma[s];
      }
      // A wheel whose markers have kept disagreeing restarts from its marker: the previous
      // angle's variance becomes a wheel's initial one (the flow still ties it to this frame's).
      reanchored =
          anchors.Update(frame, wheel_joint_of_link, prev.state + delta, var_prior.cwiseSqrt());
      Eigen::MatrixXd prev_cov = prev.covariance;
      for (const int s : reanchored) {
        prev_cov(s, s) += std::pow(InitialSigma(s), 2);
        var_prior[s] += std::pow(InitialSigma(s), 2);
      }
      st.wheels_reanchored = int(reanchored.size());
      problem.AddResidualBlock(new GaussianPriorCost(prev.state, SqrtInformation(prev_cov)),
                               nullptr, x_prev.data());
      process_sigma = sigma;  // (the process cost is added after the flow: see by_others)
      x = prev.state + delta;
      Clamp(&x);
    }

    // Measurements, grouped by link.
    auto kin = std::make_shared<KinematicsCache>(rover);
    double polar_bias = 0;  // [rad], the frame's nuisance parameter (docs/estimation.md)
    const bool with_bias = opt.use_tags && opt.tag_polar_bias_sigma > 0;
    std::map<int, bool> link_has_tags;
    std::map<int, std::vector<PointObservation>> points;
    std::map<int, std::vector<const measure::Measurement*>> point_sources;
    for (const measure::Measurement& m : frame.measurements) {
      if (m.link < 0 || m.link >= int(rover.links.size())) continue;
      double scale = 0;
      if (m.type == MeasurementType::kTagCorner) {
        if (!opt.use_tags) continue;  // (plain: robust once one is an outlier, below)
      } else if (m.type == MeasurementType::kColourMarker) {
        if (!opt.use_colour) continue;
        scale = opt.colour_robust_scale;
      } else if (m.type == MeasurementType::kCorrectionMarker) {
        if (!opt.use_correction) continue;
        const auto w = wheel_joint_of_link.find(m.link);
        if (w == wheel_joint_of_link.end()) continue;
        scale = opt.correction_robust_scale;
        if (start) {
          // At a start the marker's own angle was read in a pose not known yet (the measurer's
          // prediction: a coarse search's, a knuckle-only axle's), a radian off at times; it
          // joins the problem once the axles are placed, its angle read from its bearing then
          // (StartWheelsFromMarkers).
          start_markers.push_back(&m);
          continue;
        }
        // Start on the marker's 2 pi branch nearest the prediction, unless the marker and a
        // confident prediction disagree (then the robust loss decides).
        const int s = rover.joint_state_index[std::size_t(w->second)];
        const double measured = m.wheel_angle - rover.joints[std::size_t(w->second)].zero_offset;
        const double branch = measured + 2 * kPi * std::round((x[s] - measured) / (2 * kPi));
        if (CorrectionAgrees(std::sqrt(var_prior[s]), branch - x[s], m.wheel_angle_sigma)) {
          // A re-anchored wheel's previous angle moves with it (the flow ties the two).
          if (std::find(reanchored.begin(), reanchored.end(), s) != reanchored.end())
            x_prev[s] += branch - x[s];
          x[s] = branch;
          marker_set[std::size_t(s)] = true;
          marker_sigma[std::size_t(s)] = m.wheel_angle_sigma;
        }
      } else {
        continue;
      }
      PointObservation o;
      if (!MakeSphereObservation(m.obs, scale, &o)) continue;
      o.p_in_link = m.p_in_link;
      if (with_bias && m.type == MeasurementType::kTagCorner) {
        o.polar_bias_tangent = PolarBiasDirection(o.basis, m.obs.bearing);
        link_has_tags[m.link] = true;
      }
      points[m.link].push_back(o);
      point_sources[m.link].push_back(&m);
      ++st.used[std::size_t(m.type)];
    }
    if (!link_has_tags.empty())
      problem.AddResidualBlock(
          new GaussianPriorCost(Eigen::VectorXd::Zero(1),
                                Eigen::MatrixXd::Constant(1, 1, 1 / opt.tag_polar_bias_sigma)),
          nullptr, &polar_bias);
    std::vector<LinkBearingsCost*> point_costs;  // (the problem owns them)
    for (auto& [link, obs] : points) {
      // A tag's corners share fitted edges: whitened together (docs/estimation.md).
      std::vector<CorrelatedPoints> groups = GroupTagCorners(&point_sources[link], &obs);
      const bool bias = link_has_tags.count(link) > 0;
      auto* cost = new LinkBearingsCost(kin, rover.cam_from_mount, link, std::move(obs),
                                        std::move(groups), bias);
      point_costs.push_back(cost);
      if (bias)
        problem.AddResidualBlock(cost, nullptr, x.data(), &polar_bias);
      else
        problem.AddResidualBlock(cost, nullptr, x.data());
    }
    // Flow: only when the previous estimate is for the frame the tracks start in.
    if (opt.use_flow && !start && frame.prev_timestamp_ns == prev.timestamp_ns) {
      auto kin_prev = std::make_shared<KinematicsCache>(rover);
      const KinematicsJacobian& at_prev = kin_prev->At(prev.state.data());
      std::map<int, std::vector<FlowObservation>> tracks;
      for (const measure::Measurement& m : frame.measurements) {
        if (m.type != MeasurementType::kFlow) continue;
        const auto w = wheel_joint_of_link.find(m.link);
        if (w == wheel_joint_of_link.end() || !m.bearing_prev.allFinite()) continue;
        FlowObservation o;
        o.radius = rover.links[std::size_t(m.link)].wheel->radius;
        o.bearing_prev = m.bearing_prev.normalized();
        // Tracks whose previous ray only grazes the wheel say little and could leave it.
        Vec3d p;
        bool grazing = false;
        if (!RayCylinder(rover.cam_from_mount * at_prev.mount_from_link(m.link), o.bearing_prev,
                         o.radius, &p, &grazing) ||
            grazing)
          continue;
        if (!MakeSphereObservation(m.obs, opt.flow_robust_scale, &o)) continue;
        tracks[w->second].push_back(o);
        ++st.used[std::size_t(MeasurementType::kFlow)];
      }
      KinematicsJacobian at_guess(rover);
      at_guess.Update(x.data());
      // The rotation each wheel's tracks imply, and the one the other wheels imply for it.
      const std::map<int, double> implied =
          ImpliedRotations(rover, at_prev, at_guess, tracks, opt.min_flow_tracks_per_wheel);
      const std::map<int, double> others =
          opt.wheel_consensus ? ConsensusRotations(rover, at_prev, at_guess, implied)
                              : std::map<int, double>();
      // Per wheel: with the others (within a third of the tread's pattern, a grouser spacing,
      // of the rotation they imply), or against them (a whole number of spacings off it, within
      // a fifth of a spacing and a tenth of that rotation: a lock onto the pattern at another
      // shift; a wheel slipping against the others is neither, and keeps its flow). Acted on
      // only while at least two wheels are with the others: when most disagree (a turn of more
      // than a spacing a frame, where every wheel's search is in doubt) they cannot say.
      std::map<int, std::pair<bool, bool>> verdict = ConsensusVerdicts(
          rover, implied, others, opt.wheel_consensus_period_share, opt.flow_gate_min);
      for (auto it = tracks.begin(); it != tracks.end();) {
        const int j = it->first, s = rover.joint_state_index[std::size_t(j)];
        const auto self = implied.find(j);
        bool keep = self != implied.end();
        if (keep) {
          const double median = self->second;
          // The rotation the tracks are checked against: the prediction's. A marker that set
          // the wheel this frame moved x by its correction of the angle, not by a rotation,
          // unless the previous angle was known too (below).
          double predicted = marker_set[std::size_t(s)] ? delta[s] : x[s] - x_prev[s];
          auto [agrees, against] = verdict.at(j);
          const auto c = others.find(j);
          const int grousers =
              rover.links[std::size_t(rover.joint_child_link[std::size_t(j)])].wheel->grousers;
          const double prev_var = prev.covariance(s, s);
          const bool marker_known =
              marker_set[std::size_t(s)] && prev_var < kKnownWheelVariance && grousers > 0;
          if (marker_known) {
            predicted = x[s] - x_prev[s];
            // The marker and the previous angle, both known, say how far the wheel turned: its
            // tracks must agree, within a third of the tread's pattern (a lock at another shift
            // is a whole pattern off; world 18 of the randomised worlds: 0.31 rad, one grouser,
            // the frame after the first marker, while the wheel's speed was not known yet). The
            // other wheels do not overrule that.
            const double sd = std::sqrt(prev_var + std::pow(marker_sigma[std::size_t(s)], 2));
            const double gate = std::max({opt.flow_gate_sigmas * sd, opt.flow_gate_min,
                                          opt.wheel_consensus_period_share * 2 * kPi / grousers});
            agrees = std::abs(median - predicted) <= gate;
            against = false;
          }
          keep =
              agrees || (!marker_known && !against &&
                         std::abs(median - predicted) <=
                             std::max(opt.flow_gate_sigmas * process_sigma[s], opt.flow_gate_min));
          if (!keep) ++st.flow_wheels_rejected;
          if (against) {
            // Its tracks locked onto the tread's pattern at another shift: this frame's motion
            // is the others', with the sd of a wheel's slip against them.
            ++st.flow_wheels_against_others;
            by_others.push_back(s);
            delta[s] = c->second;
            sigma[s] = 0.1 * std::abs(c->second) + 0.01;
            process_sigma[s] = sigma[s];
            if (marker_set[std::size_t(s)])
              x_prev[s] = x[s] - c->second;
            else
              x[s] = x_prev[s] + c->second;
          } else if (keep && marker_set[std::size_t(s)]) {
            // The solve starts the wheel where its tracks put it: tracks many sigma from the
            // start lie in the flat of their robust loss, and a wheel whose speed is not known
            // yet (0.6 rad of process sigma a frame) could settle anywhere there. A correction
            // marker that set the wheel's start this frame keeps it; the previous angle's
            // start moves instead.
            x_prev[s] = x[s] - median;
          } else if (keep) {
            x[s] = std::clamp(x_prev[s] + median, lower[std::size_t(s)], upper[std::size_t(s)]);
          }
        }
        if (!keep) {
          st.used[std::size_t(MeasurementType::kFlow)] -= int(it->second.size());
          it = tracks.erase(it);
        } else {
          ++it;
        }
      }
      for (auto& [joint, obs] : tracks) {
        const std::size_t cap = std::size_t(opt.max_flow_tracks_per_wheel);
        if (cap > 0 && obs.size() > cap) {
          // Every k-th, so the kept tracks still span the visible tread.
          std::vector<FlowObservation> kept;
          for (std::size_t k = 0; k < cap; ++k) kept.push_back(obs[k * obs.size() / cap]);
          st.used[std::size_t(MeasurementType::kFlow)] -= int(obs.size() - cap);
          obs = std::move(kept);
        }
      }
      for (auto& [joint, obs] : tracks)
        problem.AddResidualBlock(
            new WheelFlowCost(kin, kin_prev, rover.cam_from_mount, joint, std::move(obs)), nullptr,
            x.data(), x_prev.data());
    }
    if (!start)
      problem.AddResidualBlock(new ProcessCost(delta, sigma), nullptr, x.data(), x_prev.data());
    if (start) {
      CoarseStart(&problem, points, coarse, &x);
      StartWheelsFromMarkers(start_markers, var_prior, &problem, &x, &st);
    }
    const auto t_solve = std::chrono::steady_clock::now();
    ceres::Solver::Summary summary =
        SolveWithinLimits(&problem, &x, &x_prev, lower, upper, opt.max_iterations, &st.at_limit);
    int iterations = int(summary.iterations.size()) - 1;
    if (opt.tag_robust_scale > 0 && summary.IsSolutionUsable() &&
        LargestPlainResidual(&problem) > kTagOutlierSigmas * kTagOutlierSigmas) {
      int robustified = 0;
      for (LinkBearingsCost* c : point_costs)
        robustified += c->RobustifyPlainPoints(opt.tag_robust_scale);
      if (robustified > 0) {
        summary = SolveWithinLimits(&problem, &x, &x_prev, lower, upper, opt.max_iterations,
                                    &st.at_limit);
        iterations += int(summary.iterations.size()) - 1;
      }
    }
    const auto t_cov = std::chrono::steady_clock::now();
    st.solve_ms = std::chrono::duration<double, std::milli>(t_cov - t_solve).count();
    st.iterations = iterations;
    st.final_cost = summary.final_cost;
    st.num_residuals = summary.num_residuals_reduced;
    st.converged = summary.termination_type == ceres::CONVERGENCE;
    const std::string failure = SolveFailure(summary, x, opt.max_cost_per_residual, &problem);
    if (!failure.empty()) {
      st.estimated = false;
      st.message = failure;
      if (have_prev) {
        carry = prev;
        carry_velocity = velocity;
        have_carry = true;
      }
      have_prev = false;
      velocity.setZero();
      velocity_known.assign(std::size_t(n), false);
      return out;
    }

    // Covariance of x: the marginal over x_prev (joint_covariance.h).
    Eigen::MatrixXd full;  // over (x, x_prev): also gives the motion's variance
    {
      StateCovarianceInput in;
      in.n = n;
      in.x = x.data();
      in.x_prev = start ? nullptr : x_prev.data();
      in.polar_bias = link_has_tags.empty() ? nullptr : &polar_bias;
      in.with_ceres = opt.covariance_with_ceres;
      in.chi2_inflation = opt.chi2_inflation;
      StateCovarianceResult c;
      st.covariance_ok = StateCovariance(&problem, in, &c);
      if (st.covariance_ok) out.covariance = c.x;
      full = c.full;
      st.variance_factor_points = c.factor_points;
      st.variance_factor_flow = c.factor_flow;
    }
    st.covariance_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_cov).count();
    if (!st.covariance_ok) {
      st.message = "covariance failed: reporting the prior's";
      out.covariance = var_prior.asDiagonal();
    }
    out.observed.assign(std::size_t(n), false);
    for (int s = 0; s < n; ++s) {
      // Observed: its value, or its motion since the previous frame (flow on a wheel whose
      // absolute angle is not known yet), is constrained beyond the prior.
      bool motion = false;
      if (!start && full.rows() >= 2 * n) {
        const double var_motion = full(s, s) + full(n + s, n + s) - 2 * full(s, n + s);
        motion =
            var_motion < (1 - opt.observed_min_reduction) * process_sigma[s] * process_sigma[s];
      }
      out.observed[std::size_t(s)] =
          st.covariance_ok &&
          (out.covariance(s, s) < (1 - opt.observed_min_reduction) * var_prior[s] || motion);
      if (!out.observed[std::size_t(s)] && !(out.covariance(s, s) > 0))
        out.covariance(s, s) = var_prior[s];  // never a zero variance for a carried joint
    }
    out.state = x;
    if (!start && st.covariance_ok && full.rows() >= 2 * n) {
      out.previous_timestamp_ns = prev.timestamp_ns;
      out.previous_state = x_prev;
      out.previous_covariance = full.block(n, n, n, n);
      out.previous_cross_covariance = full.block(n, 0, n, n);
      out.previous_tied.resize(std::size_t(n));
      for (std::size_t i = 0; i < std::size_t(n); ++i)
        out.previous_tied[i] = out.observed[i] && (kind[i] != Kind::kWheel || velocity_known[i]);
    }
    st.estimated = true;
    // Velocity: from two observed frames in a row; otherwise the last one is kept (a carried
    // joint moves on as it did), and after a start it is unknown. A carried wheel also follows
    // the rover's acceleration: its speed scales with that of the wheels still observed (they
    // roll on the same ground; steering changes their ratios slowly).
    const Eigen::VectorXd velocity_before = velocity;
    const std::vector<bool> known_before = velocity_known;
    for (int s = 0; s < n; ++s) {
      const std::size_t i = std::size_t(s);
      if (start) {
        const bool carried_wheel = have_carry && kind[i] == Kind::kWheel;
        velocity[s] = carried_wheel ? carry_velocity[s] : 0.0;
        velocity_known[i] = carried_wheel;
      } else if (out.observed[i] && prev.observed[i]) {
        // A wheel's motion is this frame's angle less the previous one as solved with it (the
        // flow ties the two): a correction marker that moves the angle (the first one a wheel
        // sees, a re-anchoring) moves both, and is not read as a speed. Read as one, it set the
        // wheel spinning at the largest rate, whose prediction then gated out the true flow.
        const double from = kind[i] == Kind::kWheel ? x_prev[s] : prev.state[s];
        velocity[s] = std::clamp((x[s] - from) / dt, -MaxRate(s), MaxRate(s));
        velocity_known[i] = true;
      } else if (std::find(by_others.begin(), by_others.end(), s) != by_others.end()) {
        // Moved by the others: their speed replaces the one its locked flow taught it.
        velocity[s] = std::clamp((x[s] - x_prev[s]) / dt, -MaxRate(s), MaxRate(s));
        velocity_known[i] = true;
      }
    }
    if (!start) {
      // Over the wheels whose speed was known before as well (AccelerationRatio).
      std::vector<bool> measured(std::size_t(n), false);
      for (std::size_t i = 0; i < std::size_t(n); ++i)
        measured[i] =
            kind[i] == Kind::kWheel && out.observed[i] && prev.observed[i] && known_before[i];
      const double ratio = AccelerationRatio(measured, velocity_before, velocity);
      for (int s = 0; s < n; ++s)
        if (ratio != 1 && kind[std::size_t(s)] == Kind::kWheel && !out.observed[std::size_t(s)] &&
            velocity_known[std::size_t(s)])
          velocity[s] = std::clamp(velocity[s] * ratio, -MaxRate(s), MaxRate(s));
    }
    prev = out;
    have_prev = true;
    return out;
  }
};

JointEstimator::JointEstimator(const kinematics::RoverModel& rover, const JointOptions& options)
    : impl_(std::make_unique<Impl>(rover, options)) {}
JointEstimator::~JointEstimator() = default;

StateEstimate JointEstimator::Estimate(const measure::FrameMeasurements& frame) {
  return impl_->Estimate(frame);
}

bool JointEstimator::Predict(TimestampNs t, Eigen::VectorXd* state) const {
  if (!impl_->have_prev) return false;
  *state = impl_->prev.state + impl_->velocity * (double(t - impl_->prev.timestamp_ns) * 1e-9);
  impl_->Clamp(state);
  return true;
}

void JointEstimator::Reset() {
  impl_->have_prev = false;
  impl_->have_carry = false;
  impl_->velocity.setZero();
  impl_->velocity_known.assign(impl_->velocity_known.size(), false);
  impl_->anchors.Reset();
  impl_->nominal_period_ns = 0;
}

}  // namespace optikin::estimate
