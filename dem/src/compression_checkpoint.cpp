// CompressionRun's checkpoint: the engine's state plus the protocol's, refused unless it was written by the
// same run (parameters, loading and spheres), so a restored run continues bit for bit.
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

constexpr char kDriverMagic[8] = {'D', 'E', 'M', 'C', 'O', 'M', 'P', '3'};

/// What a checkpoint must have been written with. The spheres enter by a 64-bit FNV-1a hash of their values in
/// the engine's order, so that a checkpoint of another model, or of this one in another numbering (builds
/// before spatial_order), is refused instead of restored onto the wrong spheres.
std::string run_signature(const CompressionRequest& r) {
  nlohmann::json j = to_json(r.params);
  j["target_strain"] = r.target_strain;
  j["record_strains"] = r.record_strains;
  j["spheres"] = r.spheres.size();
  std::uint64_t hash = 14695981039346656037ULL;
  for (const Sphere& sphere : r.spheres)
    for (const double v : {sphere.x, sphere.y, sphere.z, sphere.r}) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      for (int byte = 0; byte < 8; ++byte) hash = (hash ^ ((bits >> (8 * byte)) & 0xFF)) * 1099511628211ULL;
    }
  for (const NeckBond& b : r.network.necks)
    for (const double v : {double(b.i), double(b.j), b.area}) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      for (int byte = 0; byte < 8; ++byte) hash = (hash ^ ((bits >> (8 * byte)) & 0xFF)) * 1099511628211ULL;
    }
  j["sphere_hash"] = hash;
  j["plate_faces"] = r.network.plates.size();
  j["control_points"] = r.control_points.size();
  return j.dump();
}

void write_event(std::ostream& out, const std::optional<ContactEvent>& event) {
  binary::write_value(out, static_cast<std::uint8_t>(event.has_value()));
  binary::write_value(out, event.value_or(ContactEvent{}));
}

std::optional<ContactEvent> read_event(std::istream& in) {
  std::uint8_t present = 0;
  ContactEvent event;
  binary::read_value(in, present);
  binary::read_value(in, event);
  return present ? std::optional<ContactEvent>(event) : std::nullopt;
}

}  // namespace

void CompressionRun::save_checkpoint(const std::string& path) const {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    if (!out) throw InputError(fmt::format("cannot write checkpoint {}", path));
    system_->save_checkpoint(out);
    out.write(kDriverMagic, sizeof kDriverMagic);
    binary::write_string(out, run_signature(request_));
    binary::write_vector(out, rows_);
    binary::write_vector(out, point_records_);
    binary::write_value(out, static_cast<std::uint64_t>(frames_.size()));
    for (const auto& [label, name] : frames_) {
      binary::write_value(out, label);
      binary::write_string(out, name);
    }
    binary::write_value(out, next_record_);
    binary::write_vector(out, record_states_);
    binary::write_value(out, static_cast<std::uint8_t>(holding_));
    binary::write_value(out, hold_start_step_);
    binary::write_value(out, hold_kinetic_);
    binary::write_value(out, hold_previous_motion_);
    binary::write_vector(out, hold_low_z_);
    binary::write_vector(out, hold_high_z_);
    binary::write_vector(out, contacts_seen_);
    write_event(out, first_contact_);
    write_event(out, first_pore_closing_);
    binary::write_value(out, pore_closing_contacts_);
    binary::write_vector(out, break_strains_);
    binary::write_value(out, static_cast<std::uint8_t>(finished_));
    binary::write_value(out, wall_seconds_);
    if (!out) throw InputError(fmt::format("cannot write checkpoint {}", path));
  }
  std::filesystem::rename(partial, path);  // a crash while writing leaves the previous checkpoint intact
}

void CompressionRun::restore(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("cannot open checkpoint {}", path));
  try {
    system_->load_checkpoint(in);
    char magic[sizeof kDriverMagic];
    in.read(magic, sizeof magic);
    if (!in || !std::equal(magic, magic + sizeof magic, kDriverMagic)) throw InputError("driver state missing");
    if (binary::read_string(in) != run_signature(request_))
      throw InputError("it was written with other parameters, strains, spheres or control points");
    binary::read_vector(in, rows_);
    binary::read_vector(in, point_records_);
    std::uint64_t frames = 0;
    binary::read_value(in, frames);
    frames_.clear();
    for (std::uint64_t k = 0; k < frames; ++k) {
      double label = 0;
      binary::read_value(in, label);
      frames_.emplace_back(label, binary::read_string(in));
    }
    frames_before_this_run_ = frames_.size();
    binary::read_value(in, next_record_);
    binary::read_vector(in, record_states_);
    std::uint8_t holding = 0;
    binary::read_value(in, holding);
    holding_ = holding != 0;
    // A hold relaxes without the dashpots; the checkpoint holds its time step.
    if (holding_ && !request_.params.compression.hold_dashpots) system_->set_linear_dashpots(false);
    binary::read_value(in, hold_start_step_);
    binary::read_value(in, hold_kinetic_);
    binary::read_value(in, hold_previous_motion_);
    binary::read_vector(in, hold_low_z_);
    binary::read_vector(in, hold_high_z_);
    binary::read_vector(in, contacts_seen_);
    first_contact_ = read_event(in);
    first_pore_closing_ = read_event(in);
    binary::read_value(in, pore_closing_contacts_);
    binary::read_vector(in, break_strains_);
    std::uint8_t finished = 0;
    binary::read_value(in, finished);
    finished_ = finished != 0;
    binary::read_value(in, wall_seconds_);
  } catch (const InputError& e) {
    throw InputError(fmt::format("checkpoint {}: {}", path, e.what()));
  }
  restarted_from_ = path;
}

}  // namespace demfem::dem
