// DemSystem's checkpoint: the complete dynamic state, so a restored system continues bit for bit.
#include "demfem/dem/system.hpp"

#include <fmt/format.h>

#include <istream>
#include <ostream>

#include "binary_io.hpp"
#include "demfem/common/error.hpp"

namespace demfem::dem {
namespace {

constexpr char kCheckpointMagic[8] = {'D', 'E', 'M', 'F', 'E', 'M', 'C', '4'};

using binary::read_value;
using binary::read_vector;
using binary::write_value;
using binary::write_vector;

}  // namespace

void DemSystem::save_checkpoint(std::ostream& out) const {
  out.write(kCheckpointMagic, sizeof kCheckpointMagic);
  write_value(out, static_cast<std::uint64_t>(particles_.size()));
  for (const double v : {dt_, stable_dt_, smallest_stable_dt_, time_, skin_}) write_value(out, v);
  write_value(out, step_);
  const Particles& p = particles_;
  for (const auto* v :
       {&p.position, &p.initial_position, &p.velocity, &p.angular_velocity, &p.rotation, &p.force, &p.torque})
    write_vector(out, *v);
  write_vector(out, p.prescribed);
  write_vector(out, walls_);
  write_vector(out, wall_forces_);
  write_vector(out, bonds());
  write_vector(out, contacts());
  write_vector(out, wall_contacts_);
  write_vector(out, breaks_);
  if (!out) throw InputError("cannot write the checkpoint");
}

void DemSystem::load_checkpoint(std::istream& in) {
  char magic[sizeof kCheckpointMagic];
  in.read(magic, sizeof magic);
  if (!in || !std::equal(magic, magic + sizeof magic, kCheckpointMagic))
    throw InputError("not a demfem DEM checkpoint");
  std::uint64_t n = 0;
  read_value(in, n);
  if (n != particles_.size())
    throw InputError(fmt::format("checkpoint holds {} spheres, the model {}", n, particles_.size()));
  for (double* v : {&dt_, &stable_dt_, &smallest_stable_dt_, &time_, &skin_}) read_value(in, *v);
  read_value(in, step_);
  const std::size_t walls = walls_.size();
  Particles& p = particles_;
  for (auto* v : {&p.position, &p.initial_position, &p.velocity, &p.angular_velocity, &p.rotation, &p.force, &p.torque})
    read_vector(in, *v);
  read_vector(in, p.prescribed);
  read_vector(in, walls_);
  read_vector(in, wall_forces_);
  std::vector<Bond> bonds;
  read_vector(in, bonds);
  std::vector<Contact> contacts;
  read_vector(in, contacts);
  read_vector(in, wall_contacts_);
  read_vector(in, breaks_);
  for (const auto* v : {&p.position, &p.velocity, &p.force})
    if (v->size() != n) throw InputError("checkpoint is corrupt (array sizes differ)");
  if (walls_.size() != walls || bonds.size() != bonds_.size())
    throw InputError(fmt::format("checkpoint holds {} walls and {} bonds, this set-up {} and {}", walls_.size(),
                                 bonds.size(), walls, bonds_.size()));
  for (std::size_t b = 0; b < bonds.size(); ++b) bonds_.set(b, bonds[b]);
  contacts_.clear();
  for (const Contact& contact : contacts) {
    contacts_.append(contact.pair);
    contacts_.set(contacts_.size() - 1, contact);
  }
  ++revision_;
  // Lists are rebuilt from the restored state; contacts carry their history over by key, and a
  // rebuild at a different step changes no force (inactive list entries carry exactly zero load).
  const double smallest = smallest_stable_dt_;
  initialized_ = true;  // wall contacts new to the rebuild get the running reference gap, as in the run
  rebuild_neighbours();
  smallest_stable_dt_ = smallest;
  initialized_ = true;
}

}  // namespace demfem::dem
