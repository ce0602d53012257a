// The compression protocol (DESIGN.md §5): the sample between two plates, loaded at a constant rate to each
// record strain and held there until at rest. Its set-up is compression_setup.cpp, what it observes as it goes
// (control points, stress, contacts) compression_observers.cpp; frames and outputs are written by
// compression_output.cpp, the checkpoint by compression_checkpoint.cpp.
#include "demfem/dem/compression.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"


namespace demfem::dem {

double CompressionRun::hold_check(bool window_end) {
  const Particles& p = system_->particles();
  const std::size_t n = p.size();
  if (hold_low_z_.size() != n) {
    hold_low_z_.resize(n), hold_high_z_.resize(n);
    for (std::size_t k = 0; k < n; ++k) hold_low_z_[k] = hold_high_z_[k] = p.position[k].z;
  }
  for (std::size_t k = 0; k < n; ++k) {
    hold_low_z_[k] = std::min(hold_low_z_[k], p.position[k].z);
    hold_high_z_[k] = std::max(hold_high_z_[k], p.position[k].z);
  }
  if (!window_end) return -1.0;
  double spread2 = 0, displacement2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double spread = hold_high_z_[k] - hold_low_z_[k], u = p.position[k].z - p.initial_position[k].z;
    spread2 += spread * spread, displacement2 += u * u;
    hold_low_z_[k] = hold_high_z_[k] = p.position[k].z;
  }
  return displacement2 > 0 ? std::sqrt(spread2 / displacement2) : 0.0;
}


bool CompressionRun::run(std::int64_t max_steps) {
  const double start = wall_seconds();
  if (last_progress_ == 0.0) last_progress_ = start;
  // The unloaded frame is written by the first run, not the constructor: a refused restore leaves no output.
  if (frames_.empty() && system_->step_count() == 0 && !request_.out_dir.empty()) {
    ensure_directory(request_.out_dir + "/frames");
    write_frame(0.0);
  }
  Wall& top = system_->walls()[top_wall_];
  const CompressionParams& loading = request_.params.compression;
  // While the plate holds, the spheres' z range is widened every few steps, and at the end of every window of
  // half a transit time (at least four checks) the hold ends if the sample is at rest (CompressionParams).
  constexpr std::int64_t kHoldCheckSteps = 16;
  // A hold and the loading may step differently (hold_dashpots): the windows follow the present step.
  const auto hold_window = [&](double dt) {
    return kHoldCheckSteps * std::max<std::int64_t>(4, std::llround(0.5 * transit_time_ / dt / kHoldCheckSteps));
  };
  const auto hold_limit = [&](double dt) {
    return static_cast<std::int64_t>(std::ceil(loading.hold_transit_times * transit_time_ / dt));
  };
  // Without the dashpots (the default) a hold is dynamic relaxation by kinetic damping alone, at the longer stable
  // step of an undamped sample: the dashpots vanish at rest, so they do not move the equilibrium recorded, but
  // their correction of the step (sqrt(1 + zeta^2) - zeta) made Table 1's beta = 0.5 cost 1.7-2.9 times the steps
  // of beta = 0 on the three cases (validate CASE --stability).
  const auto hold_mode = [&](bool holding) {
    if (loading.hold_dashpots) return;
    system_->set_linear_dashpots(!holding);
    system_->retime();
  };
  for (std::int64_t done = 0; !finished_ && (max_steps < 0 || done < max_steps); ++done) {
    const double dt = system_->time_step();
    const double t_mid = system_->time() + 0.5 * dt;
    double speed = holding_ ? 0.0 : loading_velocity_ * std::min(1.0, t_mid / ramp_time_);
    bool arriving = false;
    if (loading.record_hold && !holding_) {
      // The plate stops exactly at the next record strain.
      const double remaining = (record_strains_[next_record_] - strain()) * height_;
      if (speed * dt >= remaining) speed = std::max(0.0, remaining) / dt, arriving = true;
    }
    top.velocity = {0, 0, -speed};
    for (std::int32_t k : top_plate_spheres_) system_->prescribe_velocity(k, top.velocity);
    const double previous_strain = strain();
    if (!loading.record_hold) update_control_displacements(previous_displacements_);
    system_->step();
    break_strains_.resize(system_->breaks().size(), strain());
    if (!loading.record_hold) {
      record_strain_crossings(previous_strain);
      finished_ = strain() >= request_.target_strain;
    } else if (arriving) {
      holding_ = true;
      hold_mode(true);
      hold_start_step_ = system_->step_count();
      hold_low_z_.clear();
      hold_kinetic_ = hold_previous_motion_ = 0.0;
    } else if (holding_) {
      const std::int64_t held = system_->step_count() - hold_start_step_;
      // Kinetic damping (dynamic relaxation): the motion is stopped at every peak of the kinetic energy, where
      // the sample passes its equilibrium, so the hold reaches it in a few oscillations of its slowest mode
      // instead of waiting for the contact dashpots to damp it (measured on a 100^3 Berea crop: 2.2 against
      // 4-18 thousand steps a hold). Only the path to equilibrium changes, not the equilibrium recorded.
      const double kinetic = system_->kinetic_energy();
      if (kinetic < hold_kinetic_) {
        system_->stop_motion();
        hold_kinetic_ = 0.0;
      } else {
        hold_kinetic_ = kinetic;
      }
      if (held % kHoldCheckSteps == 0) {
        const double motion = hold_check(held % hold_window(dt) == 0);
        if (motion >= 0) {
          // The motion still to come, if it keeps shrinking by the ratio q of the last two windows: a sum of
          // motion q^k, motion / (1 - q). Small motion in one window alone can be a slow mode creeping.
          const double q = hold_previous_motion_ > 0 ? motion / hold_previous_motion_ : 1.0;
          const double remaining = q < 1.0 ? motion / (1.0 - q) : std::numeric_limits<double>::infinity();
          hold_previous_motion_ = motion;
          const double tol = loading.hold_tolerance;
          const bool converged = remaining <= tol && equilibrium_measures().first <= tol;
          if (converged || held >= hold_limit(dt)) {
            record_state(record_strains_[next_record_], held, converged, std::min(remaining, 1e300));
            holding_ = false;
            hold_mode(false);
            finished_ = next_record_ >= record_strains_.size();
          }
        }
      }
    }
    if (finished_ || system_->step_count() % row_interval_ == 0) record_row();
    if (request_.progress && (system_->step_count() & 63) == 0) {
      const double now = wall_seconds();
      if (now - last_progress_ >= 2.0) {
        const double fraction = strain() / request_.target_strain;
        const double elapsed = wall_seconds_ + now - start;
        std::fprintf(stderr, "dem: step %lld  strain %.4g / %.4g (%.1f%%)  elapsed %.0f s  remaining ~%.0f s%s",
                     static_cast<long long>(system_->step_count()), strain(), request_.target_strain, 100.0 * fraction,
                     elapsed, fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0, isatty(2) ? "\r" : "\n");
        last_progress_ = now;
      }
    }
  }
  if (request_.progress && isatty(2)) std::fprintf(stderr, "\n");
  wall_seconds_ += wall_seconds() - start;
  return finished_;
}

}  // namespace demfem::dem
