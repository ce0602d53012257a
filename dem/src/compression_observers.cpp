// What the compression protocol observes as it runs (DESIGN.md §4-§5): the control points carried by their
// spheres, the stress on the plates, the rows of stress_strain.csv, the records held at rest, and the contacts
// that form (pore-closing or not). The protocol is compression.cpp, the set-up compression_setup.cpp.
#include "demfem/dem/compression.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>

#include "demfem/common/error.hpp"
#include "demfem/common/sphere_csv.hpp"


namespace demfem::dem {
namespace {

/// Contact point of a pair: the middle of the gap on the line of centres (dem-model.md §1.1).
Vec3 contact_point(const DemSystem& s, const PairKey& pair) {
  const Particles& p = s.particles();
  const Vec3 d = s.branch(pair);
  const double distance = norm(d);
  const double gap = distance - p.radius[pair.i] - p.radius[pair.j];
  return p.position[pair.i] + ((p.radius[pair.i] + 0.5 * gap) / distance) * d;
}

}  // namespace

std::vector<Vec3> read_control_points(const std::string& path) {
  const std::vector<double> v = read_number_rows(path, "x,y,z", "control-point", "control points");
  std::vector<Vec3> points;
  for (std::size_t k = 0; k < v.size(); k += 3) points.push_back({v[k], v[k + 1], v[k + 2]});
  return points;
}

std::size_t carrier_sphere(const std::vector<Sphere>& spheres, const Vec3& point) {
  std::size_t best = spheres.size();
  double best_radius = -1.0;
  std::size_t nearest = 0;
  double nearest_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const Sphere& s = spheres[k];
    const double d2 = norm2(point - Vec3{s.x, s.y, s.z});
    if (d2 <= s.r * s.r && s.r > best_radius) best = k, best_radius = s.r;
    if (d2 < nearest_d2) nearest = k, nearest_d2 = d2;
  }
  return best < spheres.size() ? best : nearest;
}

Vec3 control_point_displacement(const Vec3& point, const Vec3& initial_centre, const Vec3& centre_displacement,
                                const Vec3& rotation) {
  return centre_displacement + cross(rotation, point - initial_centre);
}

double two_point_modulus(const std::vector<StressStrainRow>& rows, double strain_from, double strain_to) {
  const auto stress_at = [&](double strain) {
    for (std::size_t k = 1; k < rows.size(); ++k)
      if (rows[k - 1].strain <= strain && strain <= rows[k].strain && rows[k].strain > rows[k - 1].strain) {
        const double w = (strain - rows[k - 1].strain) / (rows[k].strain - rows[k - 1].strain);
        return rows[k - 1].stress_zz + w * (rows[k].stress_zz - rows[k - 1].stress_zz);
      }
    throw RunError(fmt::format("the stress-strain curve does not reach strain {} for the modulus", strain));
  };
  return (stress_at(strain_to) - stress_at(strain_from)) / (strain_to - strain_from);
}

// A contact between spheres without an initial bond is pore-closing when the shortest path between them
// through the initial bond graph exceeds pore_closing_ratio x their centre distance: in a voxel sphere model
// the first new contacts are mostly neighbours within one grain whose gap was just above bond_gap, joined
// through a sphere or two (path ~ distance); two faces of a pore meet through a long detour or not at all.
// Only pairs new since the last check are searched, each once, so the cost is one scan of contacts() per
// row and a local search per new pair.
void CompressionRun::classify_new_contacts() {
  const DemSystem& s = *system_;
  std::vector<PairKey> fresh;
  for (const Contact& c : s.contacts())
    if (c.active && !std::binary_search(contacts_seen_.begin(), contacts_seen_.end(), c.pair)) fresh.push_back(c.pair);
  if (fresh.empty()) return;
  std::sort(fresh.begin(), fresh.end());
  const double ratio = request_.params.compression.pore_closing_ratio;
  for (const PairKey& pair : fresh) {
    const double distance = norm(s.branch(pair));
    const double limit = ratio * distance;
    const bool closing = !(initial_bonds_.shortest_path(pair, limit) <= limit);
    const ContactEvent event{s.step_count(), strain(), pair, contact_point(s, pair), distance, closing};
    if (!first_contact_) first_contact_ = event;
    if (closing && !first_pore_closing_) first_pore_closing_ = event;
    pore_closing_contacts_ += closing;
  }
  std::vector<PairKey> seen;
  seen.reserve(contacts_seen_.size() + fresh.size());
  std::merge(contacts_seen_.begin(), contacts_seen_.end(), fresh.begin(), fresh.end(), std::back_inserter(seen));
  contacts_seen_.swap(seen);
}

double CompressionRun::strain() const { return (top_wall_start_ - system_->walls()[top_wall_].point.z) / height_; }

void CompressionRun::update_control_displacements(std::vector<Vec3>& out) const {
  const Particles& p = system_->particles();
  out.resize(carriers_.size());
  for (std::size_t k = 0; k < carriers_.size(); ++k) {
    const std::size_t c = carriers_[k];
    out[k] = control_point_displacement(request_.control_points[k], p.initial_position[c],
                                        p.position[c] - p.initial_position[c], p.rotation[c]);
  }
}

void CompressionRun::record_row() {
  classify_new_contacts();
  const DemSystem& s = *system_;
  StressStrainRow row;
  row.step = s.step_count();
  row.time = s.time();
  row.strain = strain();
  row.top_force_z = plate_force_z(top_wall_, top_plate_spheres_);
  row.bottom_force_z = plate_force_z(bottom_wall_, bottom_plate_spheres_);
  row.stress_zz = stress_zz();
  row.kinetic_energy = s.kinetic_energy();
  row.elastic_energy = s.elastic_energy();
  if (!std::isfinite(row.kinetic_energy) || !std::isfinite(row.stress_zz))
    throw RunError(fmt::format("blow-up at step {}: non-finite energy or stress", row.step));
  const InteractionCounts counts = s.counts();
  row.bonds_intact = static_cast<std::int64_t>(counts.bonds_intact);
  row.bonds_broken = static_cast<std::int64_t>(counts.bonds_broken);
  row.contacts = static_cast<std::int64_t>(counts.contacts);
  row.pore_closing_contacts = pore_closing_contacts_;
  rows_.push_back(row);
}

double CompressionRun::stress_zz() const {
  return 0.5 * (plate_force_z(top_wall_, top_plate_spheres_) - plate_force_z(bottom_wall_, bottom_plate_spheres_)) / area_;
}

std::pair<double, double> CompressionRun::equilibrium_measures() const {
  const double top = plate_force_z(top_wall_, top_plate_spheres_), bottom = plate_force_z(bottom_wall_, bottom_plate_spheres_);
  const double largest = std::max(std::abs(top), std::abs(bottom));
  const double elastic = system_->elastic_energy();
  return {largest > 0 ? std::abs(top + bottom) / largest : 0.0, elastic > 0 ? system_->kinetic_energy() / elastic : 0.0};
}

RecordState CompressionRun::record_now(double target, std::int64_t hold_steps, bool converged, double motion) const {
  const auto [imbalance, index] = equilibrium_measures();
  RecordState r{target, system_->step_count(), hold_steps, converged, index, imbalance, motion, stress_zz()};
  r.bonds_broken = static_cast<std::int64_t>(system_->breaks().size());
  const FailureSummary f = failure();
  r.fragments = f.fragments, r.largest_fragment_share = f.largest_fragment_share;
  return r;
}

void CompressionRun::record_state(double target, std::int64_t hold_steps, bool converged, double motion) {
  update_control_displacements(current_displacements_);
  for (std::size_t k = 0; k < current_displacements_.size(); ++k)
    point_records_.push_back({static_cast<std::int32_t>(k), target, current_displacements_[k]});
  record_states_.push_back(record_now(target, hold_steps, converged, motion));
  if (!request_.out_dir.empty()) write_frame(target);
  ++next_record_;
}

void CompressionRun::record_strain_crossings(double previous_strain) {
  const double current = strain();
  if (next_record_ >= record_strains_.size() || current < record_strains_[next_record_]) return;
  const std::vector<Vec3>& previous_displacements = previous_displacements_;
  std::vector<Vec3>& now = current_displacements_;
  update_control_displacements(now);
  while (next_record_ < record_strains_.size() && current >= record_strains_[next_record_]) {
    const double target = record_strains_[next_record_];
    // Displacements are interpolated to the recorded strain between the two steps around it.
    const double w = current > previous_strain ? (target - previous_strain) / (current - previous_strain) : 1.0;
    for (std::size_t k = 0; k < now.size(); ++k)
      point_records_.push_back(
          {static_cast<std::int32_t>(k), target, previous_displacements[k] + w * (now[k] - previous_displacements[k])});
    record_states_.push_back(record_now(target, 0, true, 0.0));
    if (!request_.out_dir.empty()) write_frame(target);
    ++next_record_;
  }
}

}  // namespace demfem::dem
