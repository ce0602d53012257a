// The compression protocol's set-up (DESIGN.md §5): the sphere model checked and numbered in spatial order,
// the engine, its bonds and walls, the plates (clamped spheres, plate faces), the loaded area and the loading
// rate. The protocol is compression.cpp, what it observes compression_observers.cpp.
#include "demfem/dem/compression.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "demfem/common/error.hpp"


namespace demfem::dem {
namespace {

struct Extent {
  Vec3 lower{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity()};
  Vec3 upper{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
             -std::numeric_limits<double>::infinity()};
};

/// Bounding box of the sphere surfaces.
Extent sphere_extent(const std::vector<Sphere>& spheres) {
  Extent e;
  for (const Sphere& s : spheres) {
    const Vec3 c{s.x, s.y, s.z};
    for (int a = 0; a < 3; ++a) {
      e.lower[a] = std::min(e.lower[a], c[a] - s.r);
      e.upper[a] = std::max(e.upper[a], c[a] + s.r);
    }
  }
  return e;
}

/// The spheres on a path of bonds or neighbour pairs from the bottom plate to the top one: union-find over the
/// pairs, then the clusters holding a sphere that touches each plate (`touches(k)`: bit 0 bottom, bit 1 top).
template <class Touches>
std::vector<std::uint8_t> on_load_path(std::size_t spheres, const std::vector<Bond>& bonds,
                                       const std::vector<Contact>& neighbours, Touches touches) {
  std::vector<std::int32_t> parent(spheres);
  for (std::size_t k = 0; k < spheres; ++k) parent[k] = static_cast<std::int32_t>(k);
  const auto root = [&](std::int32_t k) {
    while (parent[static_cast<std::size_t>(k)] != k)
      k = parent[static_cast<std::size_t>(k)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(k)])];
    return k;
  };
  for (const Bond& b : bonds) parent[static_cast<std::size_t>(root(b.pair.i))] = root(b.pair.j);
  for (const Contact& c : neighbours) parent[static_cast<std::size_t>(root(c.pair.i))] = root(c.pair.j);
  std::vector<std::uint8_t> plates(spheres, 0);
  const auto cluster = [&](std::size_t k) { return static_cast<std::size_t>(root(static_cast<std::int32_t>(k))); };
  for (std::size_t k = 0; k < spheres; ++k) plates[cluster(k)] |= touches(k);
  std::vector<std::uint8_t> on_path(spheres, 0);
  for (std::size_t k = 0; k < spheres; ++k) on_path[k] = plates[cluster(k)] == 3;
  return on_path;
}

/// Coincident centres are refused before the engine numbers its spheres in spatial order, so the message names
/// the input rows.
void require_distinct_centres(const std::vector<Sphere>& spheres) {
  std::vector<std::size_t> by_centre(spheres.size());
  for (std::size_t k = 0; k < by_centre.size(); ++k) by_centre[k] = k;
  const auto centre = [&](std::size_t k) { return std::make_tuple(spheres[k].x, spheres[k].y, spheres[k].z); };
  std::sort(by_centre.begin(), by_centre.end(),
            [&](std::size_t a, std::size_t b) { return std::make_pair(centre(a), a) < std::make_pair(centre(b), b); });
  for (std::size_t k = 1; k < by_centre.size(); ++k)
    if (centre(by_centre[k - 1]) == centre(by_centre[k])) {
      const Sphere& s = spheres[by_centre[k]];
      throw InputError(fmt::format("spheres {} and {} (input rows, from 0) have the same centre ({:g}, {:g}, {:g})",
                                   by_centre[k - 1], by_centre[k], s.x, s.y, s.z));
    }
}

/// order[k] = row for every k  ->  result[row] = k.
std::vector<std::int32_t> inverse_permutation(const std::vector<std::int32_t>& order) {
  std::vector<std::int32_t> inverse(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) inverse[static_cast<std::size_t>(order[k])] = static_cast<std::int32_t>(k);
  return inverse;
}

}  // namespace

CompressionRun::CompressionRun(const CompressionRequest& request) : request_(request) {
  const EngineParams& engine = request_.params.engine;
  const CompressionParams& loading = request_.params.compression;
  engine.validate();
  loading.validate();
  require_positive("target strain", request_.target_strain);
  if (request_.target_strain >= 1.0) throw InputError("target strain must be below 1");
  if (request_.spheres.empty()) throw InputError("the sphere model holds no spheres");
  require_distinct_centres(request.spheres);
  sphere_rows_ = spatial_order(request.spheres);
  for (std::size_t k = 0; k < sphere_rows_.size(); ++k) request_.spheres[k] = request.spheres[sphere_rows_[k]];
  for (double s : request_.record_strains) {
    require_non_negative("record strain", s);
    if (s > request_.target_strain)
      throw InputError(fmt::format("record strain {} lies beyond the target strain {}", s, request_.target_strain));
  }
  record_strains_ = request_.record_strains;
  record_strains_.push_back(request_.target_strain);
  std::sort(record_strains_.begin(), record_strains_.end());
  record_strains_.erase(std::unique(record_strains_.begin(), record_strains_.end()), record_strains_.end());
  for (const Vec3& p : request_.control_points)
    for (int a = 0; a < 3; ++a) require_finite("control point coordinate", p[a]);
  if (request_.control_point_names.empty())
    for (std::size_t k = 0; k < request_.control_points.size(); ++k)
      request_.control_point_names.push_back(std::to_string(k));
  if (request_.control_point_names.size() != request_.control_points.size())
    throw InputError("control_point_names must name every control point");

  const Extent box = sphere_extent(request_.spheres);
  const double gap = engine.contact_reference_gap;
  Periodicity periodicity;
  if (loading.lateral_boundary == LateralBoundary::kPeriodic)
    for (int a = 0; a < 2; ++a) {
      periodicity.periodic[a] = true;
      periodicity.lower[a] = box.lower[a];
      periodicity.length[a] = box.upper[a] - box.lower[a];
    }
  system_ = std::make_unique<DemSystem>(engine, request_.spheres, periodicity);
  // Walls sit one reference gap outside the outermost spheres: those contacts are active from the start
  // and carry no force there, like the bonds (DESIGN.md §4 force-free reference state).
  const double bottom = std::isnan(loading.bottom_wall) ? box.lower.z - gap : loading.bottom_wall;
  const double top = std::isnan(loading.top_wall) ? box.upper.z + gap : loading.top_wall;
  system_->add_wall({{0, 0, bottom}, {0, 0, 1}, {}});
  system_->add_wall({{0, 0, top}, {0, 0, -1}, {}});
  if (loading.lateral_boundary == LateralBoundary::kWalls)
    for (int a = 0; a < 2; ++a) {
      Vec3 normal;
      normal[a] = 1.0;
      Vec3 low, high;
      low[a] = box.lower[a] - gap;
      high[a] = box.upper[a] + gap;
      system_->add_wall({low, normal, {}});
      system_->add_wall({high, -normal, {}});
    }
  height_ = box.upper.z - box.lower.z;
  if (engine.bond_rule == BondRule::kSolidNeck) {
    if (request_.network.empty())
      throw InputError(
          "bond_rule = solid_neck needs the bond network of the solid the spheres were made from (demfem spheres "
          "--network N.csv, then demfem dem --network N.csv), or bond_rule = surface_gap for the paper's pi min(R)^2 bonds");
    request_.network.validate(request_.spheres.size(), "bond network");
    // The network names input rows; the engine numbers the spheres in spatial_order.
    const std::vector<std::int32_t> engine_of = inverse_permutation(sphere_rows_);
    std::vector<NeckBond> necks;
    for (const NeckBond& b : request_.network.necks)
      necks.push_back({engine_of[static_cast<std::size_t>(b.i)], engine_of[static_cast<std::size_t>(b.j)], b.area, b.centroid});
    system_->bond_necks(necks);
    for (const PlateFace& face : request_.network.plates)
      system_->add_plate_face(face.face == LoadedFace::kBottom ? bottom_wall_ : top_wall_,
                              static_cast<std::size_t>(engine_of[static_cast<std::size_t>(face.sphere)]), face.area,
                              {face.centroid[0], face.centroid[1], face.face == LoadedFace::kBottom ? bottom : top});
  } else {
    system_->bond_initial_contacts();
  }
  initial_bonds_ = BondGraph(*system_);
  clamp_plate_spheres(bottom, top);
  system_->initialize();
  set_loaded_area(bottom, top);
  set_affine_modulus();

  top_wall_start_ = top;
  if (request_.control_point_carriers.empty()) {
    // A point in solid no sphere covers (the model's volume loss) is carried by the nearest sphere, as the FEM
    // evaluates a point outside its mesh at the mesh's nearest point; a point more than two voxels outside the box of
    // the sphere surfaces is not in the model at all (a typo, another frame).
    for (std::size_t k = 0; k < request_.control_points.size(); ++k) {
      const Vec3& p = request_.control_points[k];
      double outside = 0;
      for (int a = 0; a < 3; ++a) outside = std::max({outside, box.lower[a] - p[a], p[a] - box.upper[a]});
      if (outside > 2.0)
        throw InputError(fmt::format(
            "control point {} ({:g}, {:g}, {:g}) lies {:.4g} outside the sphere model's box [{:g}, {:g}] x [{:g}, {:g}] x "
            "[{:g}, {:g}]: it is not in the model",
            request_.control_point_names[k], p.x, p.y, p.z, outside, box.lower.x, box.upper.x, box.lower.y, box.upper.y,
            box.lower.z, box.upper.z));
      carriers_.push_back(carrier_sphere(request_.spheres, p));
    }
  } else {
    if (request_.control_point_carriers.size() != request_.control_points.size())
      throw InputError("control_point_carriers must name a sphere for every control point");
    const std::vector<std::int32_t> engine_of = inverse_permutation(sphere_rows_);
    for (const std::int32_t row : request_.control_point_carriers) {
      if (row < 0 || static_cast<std::size_t>(row) >= engine_of.size())
        throw InputError(fmt::format("control point carrier {} is not a sphere of the {}", row, engine_of.size()));
      carriers_.push_back(static_cast<std::size_t>(engine_of[static_cast<std::size_t>(row)]));
    }
  }

  // Loading rate (DESIGN.md §4): the target strain is reached after loading_transit_times P-wave transit
  // times of the sample, c = sqrt(E / rho) with E the stiffest modulus set (bond + its linear group, or the
  // contact model) and rho the spheres' mass over their volume (the density with mass_scale and density
  // scaling applied), after a linear velocity ramp over one transit time.
  const double modulus =
      std::max(system_->bonds().empty() ? 0.0 : engine.bond.young_modulus + engine.bonded_linear.young_modulus,
               engine.contact.visit([](auto law, const auto& params) { return decltype(law)::wave_modulus(params); }));
  double mass = 0, volume = 0;
  for (std::size_t k = 0; k < system_->particles().size(); ++k) {
    const double r = system_->particles().radius[k];
    mass += system_->particles().mass[k];
    volume += 4.0 / 3.0 * kPi * r * r * r;
  }
  transit_time_ = height_ / std::sqrt(modulus / (mass / volume));
  const double duration_default = loading.loading_transit_times * transit_time_;
  ramp_time_ = std::min(transit_time_, 0.5 * duration_default);
  const double travel = request_.target_strain * height_;
  loading_velocity_ =
      loading.loading_velocity > 0 ? loading.loading_velocity : travel / (duration_default - 0.5 * ramp_time_);
  if (loading.loading_velocity > 0) ramp_time_ = std::min(ramp_time_, travel / loading_velocity_);
  const double duration = travel / loading_velocity_ + 0.5 * ramp_time_;
  // A load that reaches the target before a P wave has crossed the sample once cannot have a quasi-static
  // response: the far plate has not felt it yet, and the stress and modulus would be those of a shock.
  if (duration < (1.0 - 1e-9) * transit_time_)
    throw InputError(fmt::format(
        "loading_velocity {:.4g} reaches the target strain in {:.3g} s, less than one P-wave transit time of the "
        "sample ({:.3g} s): no quasi-static response is possible; use at most {:.4g} (0 sets it from "
        "loading_transit_times)",
        loading_velocity_, duration, transit_time_, travel / (transit_time_ - 0.5 * ramp_time_)));
  const double expected_steps = duration / system_->time_step();
  if (expected_steps > 1e11)
    throw InputError(fmt::format("the run would need {:.3g} steps; raise loading_velocity", expected_steps));
  row_interval_ = std::max<std::int64_t>(1, std::llround(expected_steps / loading.stress_rows));

  record_row();
}

CompressionRun::~CompressionRun() = default;

double CompressionRun::plate_reach() const { return request_.params.engine.contact_reference_gap + 1e-9 * height_; }

// The modulus the initial bonds would give if every sphere followed a uniform axial strain e (Voigt's affine
// estimate): a bond of branch d n stretches by e d n_z^2 along n and slides by e d n_z (e_z - n_z n), so
// sigma_zz = e / V sum_b d^2 [k_n n_z^4 + k_s n_z^2 (1 - n_z^2)], with k_n, k_s the parallel bond's and its linear
// group's stiffnesses (Potyondy & Cundall 2004, eqs. 6-7) and V = loaded area x height; the plate contacts are
// left out. Where the sections follow the packing (the surface-gap rule's pi min(R)^2) this sum sets how the
// modulus moves with the sphere model (README, "Modulus over the sphere model").
void CompressionRun::set_affine_modulus() {
  const Particles& p = system_->particles();
  const Periodicity& periodic = system_->periodicity();
  double sum = 0;
  for (const Bond& b : system_->bonds()) {
    const std::size_t i = static_cast<std::size_t>(b.pair.i), j = static_cast<std::size_t>(b.pair.j);
    Vec3 branch = p.position[j] - p.position[i];
    branch.x += b.pair.shift_x * periodic.length[0];
    branch.y += b.pair.shift_y * periodic.length[1];
    const double d2 = norm2(branch);
    if (!(d2 > 0)) continue;
    const double nz2 = branch.z * branch.z / d2;
    const BondSection section = make_bond_section(request_.params.engine.bond, b.area_radius, b.stiffness_length);
    const double kn = section.normal_stiffness() + b.linear.kn, ks = section.shear_stiffness() + b.linear.ks;
    sum += d2 * (kn * nz2 * nz2 + ks * nz2 * (1 - nz2));
  }
  affine_modulus_ = area_ > 0 && height_ > 0 ? sum / (area_ * height_) : 0.0;
}

// Loaded area: the x-y extent of the spheres on a path of bonds or neighbour pairs (the engine's lists: pairs
// within the contact range and its skin) between the plates, so that spheres nothing ties to the sample (a
// stray row of a sphere CSV, a loose grain) neither widen the area nor dilute the stress; with periodic sides
// the cell's area. A model with no such path does not connect the plates.
void CompressionRun::set_loaded_area(double bottom, double top) {
  std::vector<std::uint8_t> plate(request_.spheres.size(), 0);
  for (const std::int32_t k : bottom_plate_spheres_) plate[static_cast<std::size_t>(k)] |= 1;
  for (const std::int32_t k : top_plate_spheres_) plate[static_cast<std::size_t>(k)] |= 2;
  const auto touches = [&](std::size_t k) {
    const Sphere& s = request_.spheres[k];
    return static_cast<std::uint8_t>(plate[k] | (s.z - s.r - bottom <= plate_reach() ? 1 : 0) |
                                     (top - (s.z + s.r) <= plate_reach() ? 2 : 0));
  };
  // Whether the bonds alone tie the plates together (the stability map's limit of the sphere model's eps).
  const std::vector<std::uint8_t> bonded_path = on_load_path(request_.spheres.size(), system_->bonds(), {}, touches);
  bonds_span_plates_ = std::any_of(bonded_path.begin(), bonded_path.end(), [](std::uint8_t on) { return on != 0; });
  const Periodicity& periodic = system_->periodicity();
  if (periodic.periodic[0]) {
    area_ = periodic.length[0] * periodic.length[1];
    return;
  }
  const std::vector<std::uint8_t> on_path =
      on_load_path(request_.spheres.size(), system_->bonds(), system_->contacts(), touches);
  std::vector<Sphere> loaded;
  for (std::size_t k = 0; k < on_path.size(); ++k)
    if (on_path[k]) loaded.push_back(request_.spheres[k]);
  if (loaded.empty())
    throw InputError(fmt::format("no path of bonded or neighbouring spheres connects the bottom plate (z = {:g}) "
                                 "to the top plate (z = {:g}): the sphere model does not connect the loaded faces",
                                 bottom, top));
  spheres_off_load_path_ = request_.spheres.size() - loaded.size();
  const Extent e = sphere_extent(loaded);
  area_ = (e.upper.x - e.lower.x) * (e.upper.y - e.lower.y);
}

// Clamped plates (DESIGN.md §5): the spheres that touch a plate in the reference state are its grip on the
// sample and move with it, without sliding or rotating (DemSystem::prescribe_velocity takes a sphere out of
// the integration and zeroes its spin; run() gives the top ones the plate velocity every step). Touching:
// a gap to the plane (negative when the sphere crosses it) of at most the contact reference gap g_r, the
// range of the engine's sphere-wall contact, plus 1e-9 x the sample height for the round-off of walls
// placed from the sphere extent (the default walls sit g_r outside the outermost spheres; the validation's
// walls at z = 0 and z = nz meet the first voxel layer, whose spheres have z - r = 0 exactly, r = k - 0.5).
void CompressionRun::clamp_plate_spheres(double bottom, double top) {
  if (request_.params.compression.plates != Plates::kClamped) return;
  // Under the solid-neck rule a plate holds the spheres whose part of the solid reaches it (the plate faces).
  const bool faces = request_.params.engine.bond_rule == BondRule::kSolidNeck;
  std::vector<std::uint8_t> face_of(request_.spheres.size(), 0);  // bit 0 bottom, bit 1 top, by engine number
  if (faces) {
    const std::vector<std::int32_t> engine_of = inverse_permutation(sphere_rows_);
    for (const PlateFace& f : request_.network.plates)
      face_of[static_cast<std::size_t>(engine_of[static_cast<std::size_t>(f.sphere)])] |= f.face == LoadedFace::kBottom ? 1 : 2;
  }
  for (std::size_t k = 0; k < request_.spheres.size(); ++k) {
    const Sphere& s = request_.spheres[k];
    const bool on_bottom = faces ? (face_of[k] & 1) != 0 : s.z - s.r - bottom <= plate_reach();
    const bool on_top = faces ? (face_of[k] & 2) != 0 : top - (s.z + s.r) <= plate_reach();
    if (on_bottom && on_top) throw InputError(fmt::format("clamped plates: sphere {} touches both plates", k));
    if (on_bottom) bottom_plate_spheres_.push_back(static_cast<std::int32_t>(k));
    if (on_top) top_plate_spheres_.push_back(static_cast<std::int32_t>(k));
  }
  for (const auto& [spheres, name, z] :
       {std::tuple{&bottom_plate_spheres_, "bottom", bottom}, std::tuple{&top_plate_spheres_, "top", top}}) {
    if (spheres->empty())
      throw InputError(
          fmt::format("clamped plates: no sphere touches the {} plate z = {} (gap <= {})", name, z, plate_reach()));
    for (std::int32_t k : *spheres) system_->prescribe_velocity(k, {});
  }
}

// The z-force the sample exerts on a plate. A plate is its wall together with the spheres it clamps, so
// this is the wall's contact force plus the load those spheres receive (Particles::force: their bonds,
// contacts and wall contacts, gathered in a fixed order, DESIGN.md §4 determinism, summed here in index
// order). The clamped spheres' own wall contacts are internal to the plate: they enter both terms with
// opposite signs. Roller plates clamp nothing and report the wall force alone.
double CompressionRun::plate_force_z(std::size_t wall, const std::vector<std::int32_t>& plate_spheres) const {
  double force = system_->wall_force(wall).z;
  for (std::int32_t k : plate_spheres) force += system_->particles().force[k].z;
  return force;
}

}  // namespace demfem::dem
