#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>

#include <fmt/format.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"
#include "demfem/properties/measure.hpp"
#include "demfem/study/study.hpp"

namespace demfem::study {
namespace {

meshing::Dims read_dims(TableReader& r) {
  const std::vector<double> d = r.numbers("dims");
  if (d.empty()) return {0, 0, 0};
  if (d.size() != 3 || std::any_of(d.begin(), d.end(), [](double v) { return !(v >= 1 && v <= 1e6) || v != std::floor(v); }))
    throw InputError(fmt::format("{} must be three whole numbers of voxels (1 to 1e6)", r.name("dims")));
  return {std::int64_t(d[0]), std::int64_t(d[1]), std::int64_t(d[2])};
}

/// A key of [spheres] that is one number or a list of them (a grid's axis); absent: {}.
std::vector<double> axis(TableReader& r, const std::string& key) {
  const toml::node* node = r.find(key);
  if (!node) return {};
  const std::vector<double> values = node->is_array() ? r.numbers(key) : std::vector<double>{r.number(key, 0)};
  if (values.empty()) throw InputError(fmt::format("{} is an empty list", r.name(key)));
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::find(values.begin(), values.begin() + std::ptrdiff_t(i), values[i]) != values.begin() + std::ptrdiff_t(i))
      throw InputError(fmt::format("{} lists {} twice", r.name(key), values[i]));
  return values;
}

/// [spheres] eps, r_max, r_min (each a number or a list): one model or the grid of every combination, r_min
/// outermost and eps innermost (the paper's Tables 2-3: a table per R_min, a row per R_max, a column per eps); an
/// absent r_max or r_min is no limit. `reference = {eps = .., r_max = .., r_min = ..}` names the cell the grid's
/// moduli are divided by (default: the first).
void read_sphere_models(TableReader& r, StudySpec& spec) {
  std::vector<double> eps = axis(r, "eps");
  if (eps.empty()) eps = {meshing::SphereModelParams{}.eps};
  const std::vector<double> r_max = axis(r, "r_max"), r_min = axis(r, "r_min");
  const auto optional_axis = [](const std::vector<double>& values) {
    std::vector<std::optional<double>> out(values.begin(), values.end());
    if (out.empty()) out.push_back(std::nullopt);
    return out;
  };
  for (const std::optional<double>& lower : optional_axis(r_min))
    for (const std::optional<double>& upper : optional_axis(r_max))
      for (const double e : eps) {
        meshing::SphereModelParams p;
        p.eps = e, p.r_max = upper, p.r_min = lower;
        p.validate();
        spec.sphere_models.push_back(p);
      }
  if (const toml::table* t = r.table("reference")) {
    TableReader ref(*t, r.name("reference"));
    const auto wanted = [&](const char* key) { return ref.has(key) ? std::optional<double>(ref.number(key, 0)) : std::nullopt; };
    const std::optional<double> want_eps = wanted("eps"), want_r_max = wanted("r_max"), want_r_min = wanted("r_min");
    ref.reject_unknown();
    const auto matches = [](const std::optional<double>& want, const std::optional<double>& value) { return !want || want == value; };
    const auto cell = std::find_if(spec.sphere_models.begin(), spec.sphere_models.end(), [&](const meshing::SphereModelParams& p) {
      return matches(want_eps, p.eps) && matches(want_r_max, p.r_max) && matches(want_r_min, p.r_min);
    });
    if (cell == spec.sphere_models.end())
      throw InputError(fmt::format("{} is not a cell of the grid of spheres.eps, r_max, r_min", r.name("reference")));
    spec.reference_model = std::size_t(cell - spec.sphere_models.begin());
  }
}

}  // namespace

StudySpec read_study(const std::string& path) {
  const CaseDocument document(path, {"name", "description", "rocks", "subvolumes", "loading", "spheres", "dem", "properties", "quick"},
                              "study");
  StudySpec spec;
  spec.source = path;
  TableReader top(document.root(), "");
  spec.name = top.string("name", std::filesystem::path(path).stem().string());
  top.string("description", "");
  for (const char* table : {"rocks", "subvolumes", "loading", "spheres", "dem", "properties", "quick"}) top.find(table);
  top.reject_unknown();

  const toml::table* rocks = document.table("rocks");
  if (!rocks || rocks->empty()) throw InputError(fmt::format("{}: [rocks.NAME] tables name the rocks of the study (path, dims)", path));
  TableReader rock_tables(*rocks, "rocks");
  for (const std::string& name : rock_tables.keys()) {
    const toml::table* t = rock_tables.table(name);
    if (!t) throw InputError(fmt::format("{}: rocks.{} must be a table (path, dims, voxel_size)", path, name));
    TableReader r(*t, "rocks." + name);
    RockSpec rock;
    rock.name = name;
    rock.path = r.string("path", "");
    if (rock.path.empty()) throw InputError(fmt::format("{}: rocks.{}.path is missing", path, name));
    rock.dims = read_dims(r);
    rock.voxel_size_m = r.number("voxel_size", 0);
    if (rock.voxel_size_m < 0) throw InputError(fmt::format("rocks.{}.voxel_size must be positive (metres) or 0 (unknown)", name));
    r.reject_unknown();
    spec.rocks.push_back(rock);
  }

  if (const toml::table* t = document.table("subvolumes")) {
    TableReader r(*t, "subvolumes");
    spec.size = r.integer("size", spec.size, 8, 100000);
    spec.count = int(r.integer("count", spec.count, 1, 1000000));
    spec.seed = std::uint64_t(r.integer("seed", std::int64_t(spec.seed), 0, std::numeric_limits<std::int64_t>::max()));
    r.reject_unknown();
  }
  spec.strains = {0.005, 0.01, 0.015, 0.02, 0.025, 0.03};  // the paper's nominal strains (§5)
  if (const toml::table* t = document.table("loading")) {
    TableReader r(*t, "loading");
    if (r.find("strains")) spec.strains = r.numbers("strains");
    r.reject_unknown();
  }
  if (spec.strains.empty()) throw InputError("loading.strains is empty");
  for (std::size_t i = 0; i < spec.strains.size(); ++i) {
    if (!(spec.strains[i] > 0 && spec.strains[i] < 0.5))
      throw InputError(fmt::format("loading.strains: {} is not a strain in (0, 0.5) (strain 0 is always measured)", spec.strains[i]));
    if (i > 0 && spec.strains[i] <= spec.strains[i - 1]) throw InputError("loading.strains must increase");
  }
  if (const toml::table* t = document.table("spheres")) {
    TableReader r(*t, "spheres");
    spec.spheres_per_solid_voxel = r.number("auto_spheres_per_solid_voxel", spec.spheres_per_solid_voxel);
    if (!(spec.spheres_per_solid_voxel > 0 && spec.spheres_per_solid_voxel <= 1))
      throw InputError("spheres.auto_spheres_per_solid_voxel must lie in (0, 1]");
    if (r.has("eps") || r.has("r_max") || r.has("r_min")) {
      if (r.has("auto_spheres_per_solid_voxel"))
        throw InputError("[spheres] gives either auto_spheres_per_solid_voxel (the auto model) or eps, r_max, r_min, not both");
      read_sphere_models(r, spec);
    } else if (r.has("reference")) {
      throw InputError("spheres.reference names a cell of a grid of eps, r_max, r_min, which [spheres] does not give");
    }
    r.reject_unknown();
  }
  // A study reads its states at rest (held records), where the masses do not matter: density scaling to the median
  // sphere's stable step by default (EngineParams::density_scaling_quantile): 3.5x fewer DEM steps on a 200^3 Berea
  // sample, the states' properties as close to the unscaled ones as the holds' tolerance leaves them (README, "The
  // strain study"); [dem] may set 0.
  spec.dem.engine.density_scaling_quantile = 0.5;
  dem::read_dem_table(spec.dem, document);
  spec.dem.engine.validate();
  spec.dem.compression.validate();
  if (const toml::table* t = document.table("properties")) {
    TableReader r(*t, "properties");
    spec.measure = r.string("measure", "");
    // "none": the DEM alone, no state voxelised (a modulus grid, the paper's §3.2).
    spec.measure_states = spec.measure != "none";
    if (!spec.measure_states) spec.measure.clear();
    spec.voxelize = properties::read_voxelize_options(r);
    spec.lbm_tolerance = r.number("lbm_tolerance", spec.lbm_tolerance);
    if (!(spec.lbm_tolerance > 0 && spec.lbm_tolerance < 1))
      throw InputError(fmt::format("{} must lie in (0, 1) (relative change of k per 100 steps)", r.name("lbm_tolerance")));
    r.reject_unknown();
  }
  properties::parse_property_list(spec.measure, "properties.measure");
  // Every rock is read once here: a missing or mis-sized image, or one smaller than a subvolume, stops the study
  // before its first sample.
  for (RockSpec& rock : spec.rocks) {
    meshing::ReadOptions read;
    if (rock.dims[0] > 0) read.dims = rock.dims;
    const meshing::VoxelImage image = meshing::read_image(rock.path, read);
    rock.dims = image.dims;
    if (rock.voxel_size_m == 0) rock.voxel_size_m = image.voxel_size_m;
    for (int a = 0; a < 3; ++a)
      if (image.dims[a] < spec.size)
        throw InputError(fmt::format("rocks.{}: the image ({} x {} x {}) is smaller than subvolumes.size = {}", rock.name, image.dims[0],
                                     image.dims[1], image.dims[2], spec.size));
  }
  return spec;
}

std::vector<SampleSpec> draw_samples(const StudySpec& spec) {
  // A plain modulo of a 64-bit Mersenne twister, as validate --crops: the same seed gives the same subvolumes with
  // every standard library.
  std::mt19937_64 rng(spec.seed);
  const std::size_t models = std::max<std::size_t>(1, spec.sphere_models.size());
  std::vector<SampleSpec> samples;
  for (std::size_t i = 0; i < std::size_t(spec.count); ++i) {
    SampleSpec s;
    s.subvolume = i;
    s.rock = i % spec.rocks.size();
    for (int a = 0; a < 3; ++a) s.origin[a] = std::int64_t(rng() % std::uint64_t(spec.rocks[s.rock].dims[a] - spec.size + 1));
    for (s.model = 0; s.model < models; ++s.model) {
      s.id = models > 1 ? fmt::format("s{:04d}_m{:02d}", i, s.model) : fmt::format("s{:04d}", i);
      samples.push_back(s);
    }
  }
  return samples;
}

}  // namespace demfem::study
