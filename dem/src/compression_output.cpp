// What a CompressionRun writes: ParaView frames of the spheres and bonds, the summary, and the CSV outputs.
#include "demfem/dem/compression.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <tuple>

#include "binary_io.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/vtk_writer.hpp"

namespace demfem::dem {
namespace {

/// The event with its spheres named by their input rows, the smaller first.
nlohmann::json event_json(const std::optional<ContactEvent>& event, const std::vector<std::int32_t>& sphere_rows) {
  if (!event) return nullptr;
  return {{"step", event->step},
          {"strain", event->strain},
          {"spheres", {std::min(sphere_rows[event->pair.i], sphere_rows[event->pair.j]),
                       std::max(sphere_rows[event->pair.i], sphere_rows[event->pair.j])}},
          {"location", {event->location.x, event->location.y, event->location.z}},
          {"centre_distance", event->centre_distance},
          {"pore_closing", event->pore_closing}};
}

}  // namespace

void CompressionRun::write_frame(double strain_label) {
  const DemSystem& s = *system_;
  const Particles& p = s.particles();
  vtk::PolyData data;
  // Points in the engine's order; sphere_row names each sphere's row in the input sphere model.
  vtk::Array radius{"radius", 1, {}}, displacement{"displacement", 3, {}}, velocity{"velocity", 3, {}},
      rotation{"rotation", 3, {}}, row{"sphere_row", 1, {}};
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Vec3 u = p.position[k] - p.initial_position[k];
    for (int a = 0; a < 3; ++a) {
      data.points.push_back(p.position[k][a]);
      displacement.values.push_back(u[a]);
      velocity.values.push_back(p.velocity[k][a]);
      rotation.values.push_back(p.rotation[k][a]);
    }
    radius.values.push_back(p.radius[k]);
    row.values.push_back(sphere_rows_[k]);
  }
  // The fragment each sphere belongs to (0 the largest; -1 debris, a cluster below fragment_share).
  vtk::Array fragment{"fragment", 1, {}};
  const BondClusters clusters = intact_bond_clusters(s);
  const double share = request_.params.compression.fragment_share;
  for (std::int32_t c : clusters.cluster) fragment.values.push_back(clusters.is_fragment(c, share) ? c : -1);
  data.point_data = {radius, displacement, velocity, rotation, row, fragment};
  // Bonds as lines (PFC pb_state code and the parallel bond's force |F̄_n n + F̄_s|, zero once broken); bonds
  // across a periodic boundary are not drawn.
  vtk::Array state{"bond_state", 1, {}}, force{"bond_force", 1, {}}, normal{"bond_normal_force", 1, {}},
      tensile{"bond_tensile_stress", 1, {}}, shear{"bond_shear_stress", 1, {}};
  const BondStrength strength(request_.params.engine.bond);
  for (std::size_t b = 0; b < s.bonds().size(); ++b) {
    const Bond& bond = s.bonds()[b];
    if (bond.pair.shift_x != 0 || bond.pair.shift_y != 0) continue;
    data.lines.emplace_back(bond.pair.i, bond.pair.j);
    state.values.push_back(static_cast<double>(bond.state));
    force.values.push_back(norm(bond.history.normal_force * bond.normal + bond.history.shear_force));
    normal.values.push_back(bond.history.normal_force);
    const BondStress stress = parallel_bond_stress(strength, bond.section, bond.history);
    tensile.values.push_back(stress.tensile);
    shear.values.push_back(stress.shear);
  }
  data.line_data = {state, force, normal, tensile, shear};
  const std::string name = fmt::format("frames/dem_{:04d}.vtp", frames_.size());
  vtk::write_vtp(request_.out_dir + "/" + name, data);
  frames_.emplace_back(strain_label, name);
}

void CompressionRun::discard_new_frames() {
  std::error_code ignored;  // a frame that was never written, or a folder that holds other files, stays
  for (std::size_t k = frames_before_this_run_; k < frames_.size(); ++k)
    std::filesystem::remove(request_.out_dir + "/" + frames_[k].second, ignored);
  frames_.resize(frames_before_this_run_);
  if (frames_.empty()) std::filesystem::remove(request_.out_dir + "/frames", ignored);  // removes only an empty one
}

ModulusMeasure CompressionRun::modulus() const {
  const CompressionParams& loading = request_.params.compression;
  ModulusMeasure m;
  m.strain_from = std::isnan(loading.modulus_strain_from) ? 0.25 * request_.target_strain : loading.modulus_strain_from;
  m.strain_to = std::isnan(loading.modulus_strain_to) ? 0.75 * request_.target_strain : loading.modulus_strain_to;
  m.from_held_records = loading.record_hold;
  if (!(finished_ && m.strain_to <= strain())) return m;
  // With held records the stresses come from the equilibrium states at the records (and the unloaded start),
  // interpolated linearly in strain between them; the rows in between carry the transients of each restart.
  std::vector<StressStrainRow> equilibria;
  if (loading.record_hold) {
    equilibria.push_back(rows_.front());
    for (const RecordState& r : record_states_) {
      StressStrainRow row;
      row.strain = r.strain;
      row.stress_zz = r.stress_zz;
      equilibria.push_back(row);
    }
  }
  m.value = two_point_modulus(loading.record_hold ? equilibria : rows_, m.strain_from, m.strain_to);
  return m;
}

nlohmann::json to_json(const FailureSummary& f) {
  return {{"peak_stress", f.peak_stress},
          {"peak_strain", f.peak_strain},
          {"residual_stress", f.residual_stress},
          {"final_strain", f.final_strain},
          {"bonds", f.bonds},
          {"bonds_broken", f.broken_tension + f.broken_shear},
          {"bonds_broken_tension", f.broken_tension},
          {"bonds_broken_shear", f.broken_shear},
          {"fragments", f.fragments},
          {"largest_fragment_share", f.largest_fragment_share}};
}

FailureSummary CompressionRun::failure() const {
  FailureSummary f;
  f.final_strain = strain();
  const auto peak = std::max_element(rows_.begin(), rows_.end(),
                                     [](const StressStrainRow& a, const StressStrainRow& b) { return a.stress_zz < b.stress_zz; });
  f.peak_stress = peak->stress_zz, f.peak_strain = peak->strain;
  double sum = 0;
  int count = 0;
  for (const StressStrainRow& r : rows_)
    if (r.strain >= 0.9 * f.final_strain) sum += r.stress_zz, ++count;
  f.residual_stress = sum / count;  // the last row is always in the window
  f.bonds = static_cast<std::int64_t>(system_->bonds().size());
  for (const BondBreak& b : system_->breaks()) ++(b.mode == BondState::kBrokenTension ? f.broken_tension : f.broken_shear);
  const BondClusters clusters = intact_bond_clusters(*system_);
  f.fragments = clusters.count_with_share(request_.params.compression.fragment_share);
  f.largest_fragment_share =
      static_cast<double>(clusters.sizes.front()) / static_cast<double>(system_->particles().size());
  return f;
}

nlohmann::json CompressionRun::summary() const {
  const DemSystem& s = *system_;
  nlohmann::json j = run_info();
  j["units"] = "voxel units (1 voxel = 1 m by default, DESIGN.md §2), SI otherwise; stress compression positive";
  j["parameters"] = to_json(request_.params);
  j["spheres"] = s.particles().size();
  j["bonds"] = s.bonds().size();
  j["time_step"] = s.time_step();
  j["stable_time_step"] = s.stable_time_step();
  j["smallest_stable_time_step"] = s.smallest_stable_time_step();
  j["steps"] = s.step_count();
  j["neighbour_rebuilds"] = s.neighbour_rebuilds();
  j["sample_height"] = height_;
  j["loaded_area"] = area_;
  j["spheres_off_the_load_path"] = spheres_off_load_path_;
  j["bonds_span_plates"] = bonds_span_plates_;
  j["affine_modulus"] = {{"value", affine_modulus_},
                         {"definition", "the initial bonds under a uniform axial strain (Voigt's affine estimate; plate and other contacts left "
                                        "out): sum d^2 [k_n n_z^4 + k_s n_z^2 (1 - n_z^2)] / (loaded area x height)"}};
  j["transit_time"] = transit_time_;
  j["loading_velocity"] = loading_velocity_;
  j["ramp_time"] = ramp_time_;
  j["target_strain"] = request_.target_strain;
  j["final_strain"] = strain();
  j["record_strains"] = record_strains_;
  j["finished"] = finished_;
  const ModulusMeasure modulus = this->modulus();
  j["modulus"] = {{"strain_from", modulus.strain_from},
                  {"strain_to", modulus.strain_to},
                  {"formula", "(stress2 - stress1) / (strain2 - strain1)"},
                  {"from", modulus.from_held_records ? "held records" : "stress_strain.csv rows"},
                  {"value", modulus.value ? nlohmann::json(*modulus.value) : nlohmann::json(nullptr)}};
  const double from = modulus.strain_from, to = modulus.strain_to;
  // Quasi-static index: kinetic / elastic energy, worst over the modulus window and at the end. (Early in the
  // run the affine velocity field alone makes it large: KE/E ~ (target/strain)^2 / (3 transit_times^2).)
  // No row in the window (a run too short for its rows): null, not a reassuring 0.
  nlohmann::json worst = nullptr;
  for (const StressStrainRow& r : rows_)
    if (r.strain >= from && r.strain <= to && r.elastic_energy > 0)
      worst = std::max(worst.is_null() ? 0.0 : worst.get<double>(), r.kinetic_energy / r.elastic_energy);
  const StressStrainRow& last = rows_.back();
  j["quasi_static_index"] = {{"max_in_modulus_window", worst},
                             {"final", last.elastic_energy > 0 ? last.kinetic_energy / last.elastic_energy : 0.0}};
  // The state behind every recorded strain (CompressionParams::record_hold).
  nlohmann::json records = nlohmann::json::array();
  double worst_record = 0;
  std::size_t unconverged = 0;
  for (const RecordState& r : record_states_) {
    records.push_back({{"strain", r.strain}, {"step", r.step}, {"hold_steps", r.hold_steps}, {"converged", r.converged},
                       {"quasi_static_index", r.quasi_static_index}, {"force_imbalance", r.force_imbalance},
                       {"motion", r.motion}, {"stress_zz", r.stress_zz}, {"bonds_broken", r.bonds_broken},
                       {"fragments", r.fragments}, {"largest_fragment_share", r.largest_fragment_share}});
    worst_record = std::max(worst_record, r.quasi_static_index);
    unconverged += !r.converged;
  }
  j["records"] = records;
  j["quasi_static_index"]["max_at_records"] = worst_record;
  j["records_not_in_equilibrium"] = unconverged;
  j["bonds_broken"] = last.bonds_broken;
  j["plate_spheres"] = {{"bottom", bottom_plate_spheres_.size()}, {"top", top_plate_spheres_.size()}};
  // Contact onset, checked at every row of stress_strain.csv: the first contact between spheres without an
  // initial bond, and the first that closes a pore (classify_new_contacts).
  j["first_contact_strain"] = first_contact_ ? nlohmann::json(first_contact_->strain) : nlohmann::json(nullptr);
  j["first_contact"] = event_json(first_contact_, sphere_rows_);
  j["pore_closing_contact_strain"] =
      first_pore_closing_ ? nlohmann::json(first_pore_closing_->strain) : nlohmann::json(nullptr);
  j["pore_closing_contact"] = event_json(first_pore_closing_, sphere_rows_);
  j["contacts_formed"] = contacts_seen_.size();
  j["pore_closing_contacts"] = pore_closing_contacts_;
  j["breaks"] = s.breaks().size();
  const FailureSummary f = failure();
  j["failure"] = to_json(f);
  j["failure"]["residual_stress_window"] = "mean of the stress rows over the last tenth of the strain reached";
  j["failure"]["fragment_share"] = request_.params.compression.fragment_share;
  j["wall_s"] = wall_seconds_;
  if (!restarted_from_.empty()) j["restarted_from"] = restarted_from_;
  return j;
}

void CompressionRun::write_outputs() const {
  const std::string& dir = request_.out_dir;
  if (dir.empty()) return;
  ensure_directory(dir);
  const auto open = [](const std::string& path) {
    std::ofstream out(path);
    if (!out) throw InputError(fmt::format("cannot write {}", path));
    return out;
  };
  {
    std::ofstream out = open(dir + "/stress_strain.csv");
    out << "step,time,strain,stress_zz,top_force_z,bottom_force_z,kinetic_energy,elastic_energy,bonds_intact,"
           "bonds_broken,contacts,pore_closing_contacts\n";
    for (const StressStrainRow& r : rows_)
      out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", r.step, r.time, r.strain, r.stress_zz, r.top_force_z,
                         r.bottom_force_z, r.kinetic_energy, r.elastic_energy, r.bonds_intact, r.bonds_broken,
                         r.contacts, r.pore_closing_contacts);
  }
  {
    std::ofstream out = open(dir + "/points.csv");
    out << "point,strain,ux,uy,uz\n";
    for (const PointRecord& r : point_records_)
      out << fmt::format("{},{},{},{},{}\n", request_.control_point_names[r.point], r.strain, r.displacement.x,
                         r.displacement.y, r.displacement.z);
  }
  {
    std::ofstream out = open(dir + "/breaks.csv");
    out << "step,time,strain,bond,sphere_i,sphere_j,mode,x,y,z\n";
    for (std::size_t k = 0; k < system_->breaks().size(); ++k) {
      const BondBreak& b = system_->breaks()[k];
      const Bond& bond = system_->bonds()[b.bond];
      out << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", b.step, b.time, break_strains_[k], b.bond, sphere_rows_[bond.pair.i],
                         sphere_rows_[bond.pair.j],
                         b.mode == BondState::kBrokenTension ? "tension" : "shear", b.location.x, b.location.y,
                         b.location.z);
    }
  }
  write_json(dir + "/run.json", summary());
  vtk::write_pvd(dir + "/dem.pvd", frames_);
}

}  // namespace demfem::dem
