#include "demfem/validation/case.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "demfem/common/case_table.hpp"
#include "demfem/meshing/distance_map.hpp"
#include "demfem/properties/measure.hpp"
#include "demfem/properties/voxelize.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"

namespace demfem::validation {
namespace {

/// A validate run holds at least the image, its cleaned copy and the distance map (1 + 1 + 4 bytes a voxel):
/// an image size beyond the machine's memory is refused with the figure, not met by std::bad_alloc later.
void require_image_fits_in_memory(const std::string& key, const std::array<double, 3>& dims) {
  const double voxels = dims[0] * dims[1] * dims[2], bytes = 6.0 * voxels;
  if (bytes > physical_memory_bytes())
    throw InputError(fmt::format("{}: an image of {:g} x {:g} x {:g} voxels needs at least {:.3g} GB (6 bytes a voxel), "
                                 "more than this machine's {:.3g} GB",
                                 key, dims[0], dims[1], dims[2], bytes / 1e9, physical_memory_bytes() / 1e9));
}

namespace fs = std::filesystem;

GeometrySpec read_geometry(const toml::table& table, const fs::path& case_dir) {
  TableReader r(table, "geometry");
  GeometrySpec g;
  const std::string source = r.string("source", "");
  g.voxel_size_m = r.number("voxel_size_m", 0);
  require_non_negative("geometry.voxel_size_m", g.voxel_size_m);
  if (source == "generator") {
    g.source = GeometrySpec::Source::kGenerator;
    g.lattice = r.string("lattice", "");
    const double size = r.number("size", 100);
    if (size != std::floor(size) || size < 4) throw InputError("geometry.size must be an integer >= 4");
    require_image_fits_in_memory("geometry.size", {size, size, size});
    g.size = int(size);
    if (g.lattice == "fcc") {
      g.fcc.corner = r.number("corner_radius", g.fcc.corner);
      g.fcc.top_bottom_face = r.number("top_bottom_face_radius", g.fcc.top_bottom_face);
      g.fcc.side_face = r.number("side_face_radius", g.fcc.side_face);
    } else if (g.lattice == "bcc") {
      g.bcc.corner = r.number("corner_radius", g.bcc.corner);
      g.bcc.centre = r.number("centre_radius", g.bcc.centre);
    } else {
      throw InputError(fmt::format("geometry.lattice must be \"fcc\" or \"bcc\", got \"{}\"", g.lattice));
    }
  } else if (source == "file") {
    g.source = GeometrySpec::Source::kFile;
    const std::string path = r.string("path", "");
    if (path.empty()) throw InputError("geometry.path is missing");
    g.path = fs::path(path).is_absolute() ? path : (case_dir / path).string();
    if (!fs::exists(g.path)) throw InputError(fmt::format("geometry.path: {} does not exist", g.path));
    const std::vector<double> dims = r.numbers("dims");
    if (!dims.empty()) {
      if (dims.size() != 3) throw InputError("geometry.dims needs three values [nx, ny, nz]");
      meshing::Dims d{};
      for (int a = 0; a < 3; ++a)
        if (dims[a] != std::floor(dims[a]) || dims[a] < 1) throw InputError("geometry.dims must be positive integers");
      require_image_fits_in_memory("geometry.dims", {dims[0], dims[1], dims[2]});
      for (int a = 0; a < 3; ++a) d[a] = std::int64_t(dims[a]);
      g.read.dims = d;
    }
    for (double v : r.numbers("solid")) {
      if (v != std::floor(v) || v < 0 || v > 255) throw InputError("geometry.solid values must be integers 0-255");
      g.read.phase.solid_values.push_back(int(v));
    }
    if (r.find("threshold")) g.read.phase.threshold = r.number("threshold", 0);
    const std::vector<double> crop = r.numbers("crop");
    if (!crop.empty()) {
      if (crop.size() != 6 || std::any_of(crop.begin(), crop.end(), [](double v) { return v != std::floor(v) || v < 0; }))
        throw InputError("geometry.crop needs six non-negative integers [x0, y0, z0, nx, ny, nz]");
      g.read.crop = meshing::Crop{{std::int64_t(crop[0]), std::int64_t(crop[1]), std::int64_t(crop[2])},
                                  {std::int64_t(crop[3]), std::int64_t(crop[4]), std::int64_t(crop[5])}};
    }
  } else {
    throw InputError(fmt::format("geometry.source must be \"generator\" or \"file\", got \"{}\"", source));
  }
  if (const toml::table* predicted = r.table("predicted_contact_strain")) {
    TableReader p(*predicted, "geometry.predicted_contact_strain");
    for (const auto& [key, node] : *predicted) {
      const std::string k(key.str());
      g.predicted_contact_strain[k] = p.number(k, 0);
    }
  }
  r.reject_unknown();
  return g;
}

/// A [spheres] table, or a sweep entry that changes some keys of `s` (the case's model).
meshing::SphereModelParams read_spheres(const toml::table& table, const std::string& where, meshing::SphereModelParams s = {},
                                        SphereAuto* automatic = nullptr) {
  TableReader r(table, where);
  if (automatic) {  // the case's own [spheres]: auto unless a model is given
    const bool given = r.find("eps") || r.find("r_max") || r.find("r_min");
    if (r.find("auto")) {
      const bool v = r.boolean("auto", true);
      if (v && given) throw InputError(r.name("auto") + " = true picks eps, r_max and r_min itself: remove them, or set auto = false");
      automatic->enabled = v;
    } else {
      automatic->enabled = !given;
    }
    automatic->spheres_per_solid_voxel =
        require_positive(r.name("auto_spheres_per_solid_voxel"), r.number("auto_spheres_per_solid_voxel", automatic->spheres_per_solid_voxel));
  }
  s.eps = r.number("eps", s.eps);
  if (r.find("r_max")) s.r_max = r.number("r_max", 0);
  if (r.find("r_min")) s.r_min = r.number("r_min", 0);
  const std::string outside = r.string("outside", s.outside == meshing::OutsideIs::kVoid ? "void" : "solid");
  if (outside != "void" && outside != "solid") throw InputError(r.name("outside") + " must be \"void\" or \"solid\"");
  s.outside = outside == "void" ? meshing::OutsideIs::kVoid : meshing::OutsideIs::kSolid;
  r.reject_unknown();
  try {
    s.validate();
  } catch (const InputError& e) {
    throw InputError(where + "." + e.what());
  }
  return s;
}

ReferenceCheck read_reference_check(const toml::table* table) {
  ReferenceCheck check;
  if (!table) return check;
  TableReader r(*table, "reference_check");
  check.mesh_scale = r.number("mesh_scale", check.mesh_scale);
  check.order = r.number("order", check.order);
  const double refinements = r.number("max_refinements", check.max_refinements);
  if (refinements < 0 || refinements > 6 || refinements != std::floor(refinements))
    throw InputError("reference_check.max_refinements must be an integer from 0 to 6");
  check.max_refinements = int(refinements);
  check.max_dofs = require_positive("reference_check.max_dofs", r.number("max_dofs", check.max_dofs));
  r.reject_unknown();
  if (check.mesh_scale < 0 || check.mesh_scale == 1)
    throw InputError("reference_check.mesh_scale must be positive and not 1 (or 0: no check)");
  require_positive("reference_check.order", check.order);
  return check;
}

CropsSpec read_crops(const toml::table* table) {
  CropsSpec crops;
  if (!table) return crops;
  crops.from_table = true;
  TableReader r(*table, "crops");
  crops.count = int(r.integer("count", crops.count, 1, 100000));
  crops.size = int(r.integer("size", crops.size, 8, 100000));
  crops.seed = std::uint64_t(r.integer("seed", std::int64_t(crops.seed), 0, 9'000'000'000'000'000LL));
  crops.frames = r.boolean("frames", crops.frames);
  r.reject_unknown();
  return crops;
}

/// [sweep]; without the table: the case's sphere model at eps 0.5, its own eps and 1.5, meshes 2, 1.5 and
/// 1 times the case's sizes, degrees 1 and 2.
SweepSpec read_sweep(const toml::table* table, const meshing::SphereModelParams& case_spheres) {
  SweepSpec sweep;
  for (double eps : {0.5, case_spheres.eps, 1.5}) {
    meshing::SphereModelParams s = case_spheres;
    s.eps = eps;
    if (std::none_of(sweep.spheres.begin(), sweep.spheres.end(), [&](const auto& t) { return t.eps == eps; })) sweep.spheres.push_back(s);
  }
  if (!table) return sweep;
  sweep.from_table = true;
  TableReader r(*table, "sweep");
  if (const toml::node* node = r.find("spheres")) {
    const toml::array* entries = node->as_array();
    if (!entries || entries->empty()) throw InputError("sweep.spheres must be a non-empty array of tables");
    sweep.spheres.clear();
    for (std::size_t k = 0; k < entries->size(); ++k) {
      const toml::table* entry = entries->get(k)->as_table();
      if (!entry) throw InputError("sweep.spheres must be an array of tables like {eps = 0.9, r_max = 6.5}");
      sweep.spheres.push_back(read_spheres(*entry, fmt::format("sweep.spheres[{}]", k), case_spheres));
    }
  }
  if (r.find("mesh_scales")) {
    sweep.mesh_scales = r.numbers("mesh_scales");
    if (sweep.mesh_scales.empty()) throw InputError("sweep.mesh_scales is empty");
    for (double scale : sweep.mesh_scales) require_positive("sweep.mesh_scales", scale);
  }
  if (r.find("degrees")) {
    sweep.degrees.clear();
    for (double d : r.numbers("degrees")) {
      if (d != 1 && d != 2) throw InputError(fmt::format("sweep.degrees: degree {} (FE_SimplexP degree 1 or 2)", d));
      sweep.degrees.push_back(int(d));
    }
    if (sweep.degrees.empty()) throw InputError("sweep.degrees is empty");
  }
  r.reject_unknown();
  return sweep;
}

PropertiesSpec read_properties(const toml::table* table, const LoadingSpec& loading) {
  PropertiesSpec spec;
  if (!table) return spec;
  spec.enabled = true;
  TableReader r(*table, "properties");
  spec.strains = r.numbers("strains");
  for (double s : spec.strains)
    if (std::none_of(loading.strains.begin(), loading.strains.end(), [&](double l) { return std::abs(l - s) <= 1e-12; }))
      throw InputError(fmt::format("properties.strains: {} is not one of the [loading] strains (the DEM records its states there)", s));
  spec.measure = r.string("measure", "");
  properties::parse_property_list(spec.measure, r.name("measure"));  // checked before any model runs
  spec.voxelize = properties::read_voxelize_options(r);  // checked before any model runs
  r.reject_unknown();
  return spec;
}

FractureSpec read_fracture(const toml::table* table) {
  FractureSpec spec;
  if (!table) return spec;
  spec.enabled = true;
  TableReader r(*table, "fracture");
  spec.convergence_check = r.boolean("convergence_check", spec.convergence_check);
  spec.peak_tolerance = r.number("peak_tolerance", spec.peak_tolerance);
  if (!(spec.peak_tolerance > 0 && spec.peak_tolerance < 1))
    throw InputError("fracture.peak_tolerance must lie in (0, 1) (a relative change of the peak stress)");
  spec.max_rate_halvings = int(r.integer("max_rate_halvings", spec.max_rate_halvings, 1, 10));
  if (const toml::table* paper = r.table("paper")) {
    TableReader p(*paper, "fracture.paper");
    for (const auto& [key, node] : *paper) spec.paper[std::string(key.str())] = p.number(std::string(key.str()), 0);
  }
  r.reject_unknown();
  return spec;
}

StabilitySpec read_stability(const toml::table* table) {
  StabilitySpec spec;
  if (!table) return spec;
  spec.from_table = true;
  TableReader r(*table, "stability");
  spec.strain_to = r.number("strain_to", spec.strain_to);
  if (!(spec.strain_to > 0 && spec.strain_to < 1)) throw InputError("stability.strain_to must lie in (0, 1)");
  const auto list = [&](const char* key, std::vector<double>& values, double least, bool least_included) {
    if (!r.find(key)) return;
    values = r.numbers(key);
    if (values.empty()) throw InputError(fmt::format("{} is empty", r.name(key)));
    for (double v : values)
      if (least_included ? v < least : v <= least)
        throw InputError(fmt::format("{}: {} is {} {}", r.name(key), v, least_included ? "below" : "not above", least));
  };
  list("time_step_factors", spec.time_step_factors, 0, false);
  list("loading_transit_times", spec.loading_transit_times, 0, false);
  list("damping_ratios", spec.damping_ratios, 0, true);
  list("eps", spec.eps, 0, false);
  list("radius_edge_ratios", spec.radius_edge_ratios, 2, true);
  spec.fem_reference_scale = r.number("fem_reference_scale", spec.fem_reference_scale);
  if (!(spec.fem_reference_scale > 0 && spec.fem_reference_scale < 1))
    throw InputError("stability.fem_reference_scale must lie in (0, 1): the reference is finer than the case's mesh");
  if (r.find("numerical_tolerance")) spec.numerical_tolerance = require_positive("stability.numerical_tolerance", r.number("numerical_tolerance", 0));
  r.reject_unknown();
  return spec;
}

LoadingSpec read_loading(const toml::table* table) {
  LoadingSpec l;
  for (int i = 0; i <= 20; ++i) l.strains.push_back(0.005 * i);
  if (!table) return l;
  TableReader r(*table, "loading");
  if (r.find("strains")) {
    l.strains = r.numbers("strains");
    if (l.strains.empty()) throw InputError("loading.strains is empty");
    for (std::size_t i = 0; i < l.strains.size(); ++i) {
      if (l.strains[i] < 0) throw InputError(fmt::format("loading.strains: negative strain {} (compression is positive)", l.strains[i]));
      if (l.strains[i] >= 1) throw InputError(fmt::format("loading.strains: strain {} is not below 1", l.strains[i]));
      if (i > 0 && l.strains[i] <= l.strains[i - 1]) throw InputError("loading.strains must increase");
    }
  }
  l.boundary = r.string("boundary", l.boundary);
  if (l.boundary != "roller" && l.boundary != "clamped")
    throw InputError(fmt::format("loading.boundary must be \"roller\" or \"clamped\", got \"{}\"", l.boundary));
  r.reject_unknown();
  return l;
}

Tolerances read_tolerances(const toml::table* table) {
  Tolerances t;
  if (!table) return t;
  TableReader r(*table, "tolerances");
  // Absent: reported, not judged (-1). Given: a limit, so not negative.
  for (auto [key, limit] : {std::pair{"pre_contact_rel_rms_uz", &t.pre_contact_rel_rms_uz}, std::pair{"rel_rms_uz", &t.rel_rms_uz},
                            std::pair{"max_abs_uz", &t.max_abs_uz}})
    if (r.find(key)) *limit = require_non_negative(r.name(key), r.number(key, 0));
  r.reject_unknown();
  return t;
}

SectionSpec read_section(const toml::table* table) {
  SectionSpec s;
  if (!table) return s;
  TableReader r(*table, "section");
  const std::string axis = r.string("axis", "y");
  if (axis != "x" && axis != "y" && axis != "z") throw InputError("section.axis must be \"x\", \"y\" or \"z\"");
  s.axis = axis[0] - 'x';
  s.position = r.number("position", -1);
  r.reject_unknown();
  return s;
}

}  // namespace

Case load_case(const std::string& path) { return load_case(CaseDocument(path)); }

Case load_case(const CaseDocument& document) {
  const std::string& path = document.path();
  const toml::table& root = document.root();
  const std::vector<ControlPoint> points = read_case_points(document);  // its errors name the file
  try {
    TableReader r(root, "");
    Case c;
    c.file = path;
    c.name = r.string("name", fs::path(path).stem().string());
    r.string("description", "");
    const toml::table* geometry = r.table("geometry");
    if (!geometry) throw InputError("the [geometry] table is missing");
    c.geometry = read_geometry(*geometry, fs::path(path).parent_path());
    if (const toml::table* spheres = r.table("spheres")) {
      c.spheres = read_spheres(*spheres, "spheres", {}, &c.spheres_auto);
    } else {
      c.spheres_auto.enabled = true;
    }
    // The validation lattices come with the sphere models their sweeps chose; auto is for images of rock.
    if (c.geometry.source == GeometrySpec::Source::kGenerator && !(r.table("spheres") && r.table("spheres")->contains("auto")))
      c.spheres_auto.enabled = false;
    // The box the [geometry] states (the one box_fraction points are read against; 0 when a header holds it).
    const std::array<double, 3> dims = case_geometry_box(document).value_or(std::array<double, 3>{0, 0, 0});
    if (const toml::table* point_table = r.table("points"); point_table && point_table->contains("clearance")) {
      c.point_clearance = TableReader(*point_table, "points").number("clearance", 0);
      if (!(*c.point_clearance >= 0 && *c.point_clearance <= kMaxPointClearance))
        throw InputError(fmt::format("points.clearance = {}: a distance in voxels from 0 to {} (a voxel {} deep is {} from the pore)",
                                     *c.point_clearance, kMaxPointClearance, kPointDepth, kMaxPointClearance));
    }
    for (const ControlPoint& p : points) {
      for (int a = 0; a < 3; ++a)
        if (dims[a] > 0 && (p.xyz[a] < 0 || p.xyz[a] > dims[a]))
          throw InputError(fmt::format("points.{} = [{}, {}, {}] lies outside the image box [0,{}]x[0,{}]x[0,{}]", p.id, p.xyz[0],
                                       p.xyz[1], p.xyz[2], dims[0], dims[1], dims[2]));
      c.points.push_back(p);
    }
    c.loading = read_loading(r.table("loading"));
    c.tolerances = read_tolerances(r.table("tolerances"));
    c.section = read_section(r.table("section"));
    c.reference_check = read_reference_check(r.table("reference_check"));
    c.sweep = read_sweep(r.table("sweep"), c.spheres);
    c.crops = read_crops(r.table("crops"));
    c.properties = read_properties(r.table("properties"), c.loading);
    c.fracture = read_fracture(r.table("fracture"));
    c.stability = read_stability(r.table("stability"));
    if (c.fracture.enabled)
      for (const char* unused : {"fem", "mesh", "tolerances", "reference_check", "sweep", "crops", "properties", "section", "stability"})
        if (root.contains(unused))
          throw InputError(fmt::format("[{}] has no use in a fracture case (the DEM alone runs): remove it", unused));
    if (c.section.position >= 0 && dims[c.section.axis] > 0 && c.section.position > dims[c.section.axis])
      throw InputError("section.position lies outside the image box");
    // Tables that belong to other modules: they read and check their own keys.
    for (const char* owned : {"dem", "fem", "mesh", "quick"}) r.table(owned);
    r.reject_unknown();
    return c;
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", path, e.what()));
  }
}

meshing::VoxelImage case_image(const Case& c) {
  const GeometrySpec& g = c.geometry;
  meshing::VoxelImage image;
  if (g.source == GeometrySpec::Source::kGenerator) {
    image = meshing::rasterize_lattice(g.lattice == "fcc" ? meshing::fcc_sites(g.size, g.fcc) : meshing::bcc_sites(g.size, g.bcc),
                                       g.size);
  } else {
    image = meshing::read_image(g.path, g.read);
  }
  if (g.voxel_size_m > 0) image.voxel_size_m = g.voxel_size_m;
  return image;
}

namespace {

/// The distance from x to the nearest pore voxel (as a cube; the outside of the image is pore), when it is below
/// `reach`; else `reach`: only the voxels within reach are scanned.
double distance_to_pore(const std::array<double, 3>& x, const meshing::VoxelImage& solid, double reach) {
  double nearest2 = reach * reach;
  std::int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::int64_t(std::floor(x[a] - reach)) - 1;
    hi[a] = std::int64_t(std::floor(x[a] + reach)) + 1;
  }
  for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
    for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
      for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
        const bool inside = i >= 0 && j >= 0 && k >= 0 && i < solid.nx() && j < solid.ny() && k < solid.nz();
        if (inside && solid.solid(i, j, k)) continue;
        const std::int64_t corner[3] = {i, j, k};
        double d2 = 0;
        for (int a = 0; a < 3; ++a) {
          const double gap = std::max({double(corner[a]) - x[a], 0.0, x[a] - double(corner[a] + 1)});
          d2 += gap * gap;
        }
        nearest2 = std::min(nearest2, d2);
      }
  return std::sqrt(nearest2);
}

}  // namespace

std::vector<ResolvedPoint> resolve_points(const std::vector<ControlPoint>& points, const meshing::VoxelImage& solid, double clearance) {
  if (solid.count_solid() == 0) throw InputError("the solid is empty: no control point can be placed");
  std::vector<ResolvedPoint> out;
  std::vector<std::uint32_t> depth2;  // squared distance to the pore, computed for the first point that moves
  std::uint32_t wanted = 0;
  for (const ControlPoint& p : points) {
    ResolvedPoint r;
    r.point = p;
    r.requested = p.xyz;
    std::int64_t v[3];
    for (int a = 0; a < 3; ++a) {
      if (p.xyz[a] < 0 || p.xyz[a] > double(solid.dims[a]))
        throw InputError(fmt::format("point {} lies outside the image box", p.id));
      v[a] = std::min<std::int64_t>(solid.dims[a] - 1, std::int64_t(std::floor(p.xyz[a])));
    }
    r.in_pore = !solid.solid(v[0], v[1], v[2]);
    if (!r.in_pore) r.surface_distance = distance_to_pore(p.xyz, solid, clearance);
    if (r.in_pore || r.surface_distance < clearance) {
      // The nearest solid voxel centre kPointDepth voxels or more from the pore (any solid voxel where none
      // is that deep; ties: smallest linear index), by a scan of the image: a handful of points per case, so
      // the O(N) search is cheaper than any index. The solid's surface is no place to measure it: there the
      // FEM mesh's surface (within facet_distance of the voxels') can leave the point outside the mesh, where
      // the FEM answers for the mesh's nearest point, a different one on every mesh (a Berea crop's point on a
      // voxel corner kept its reference from converging before 2.2M DoFs, session 22); and the voxel corners
      // concentrate strain that neither model resolves.
      if (depth2.empty()) {
        depth2 = meshing::squared_distance_map(solid);  // the outside counts as pore: never kNoVoid
        const std::uint32_t deep = kPointDepth * kPointDepth;
        wanted = std::any_of(depth2.begin(), depth2.end(), [&](std::uint32_t d) { return d >= deep; }) ? deep : 1;
      }
      if (!r.in_pore && wanted < kPointDepth * kPointDepth) {  // no voxel is deeper: a point in the solid stays
        out.push_back(r);
        continue;
      }
      double best = std::numeric_limits<double>::infinity();
      std::array<double, 3> best_centre{};
      std::uint32_t best_depth2 = 0;
      for (std::int64_t k = 0; k < solid.nz(); ++k)
        for (std::int64_t j = 0; j < solid.ny(); ++j)
          for (std::int64_t i = 0; i < solid.nx(); ++i) {
            const std::uint32_t depth = depth2[solid.index(i, j, k)];
            if (depth < wanted) continue;
            const double dx = i + 0.5 - p.xyz[0], dy = j + 0.5 - p.xyz[1], dz = k + 0.5 - p.xyz[2];
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best) {
              best = d2;
              best_centre = {i + 0.5, j + 0.5, k + 0.5};
              best_depth2 = depth;
            }
          }
      r.point.xyz = best_centre;
      r.moved = true;
      r.moved_by = std::sqrt(best);
      r.depth = std::sqrt(double(best_depth2));
    }
    out.push_back(r);
  }
  return out;
}

std::string moved_reason(const ResolvedPoint& p) {
  return p.in_pore ? std::string("in pore") : fmt::format("{:.3g} voxels from the pore", p.surface_distance);
}

std::vector<std::string> list_cases(const std::string& folder) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.path().extension() == ".toml") names.push_back(entry.path().stem().string());
  if (ec) throw InputError(fmt::format("cannot list cases in {}: {}", folder, ec.message()));
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace demfem::validation
