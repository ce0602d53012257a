#include "stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include <fmt/format.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/fem/case_table.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/fidelity.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/solid_network.hpp"
#include "demfem/meshing/sphere_report.hpp"
#include "demfem/validation/resolved_case.hpp"

namespace demfem::validation {
namespace {

/// Monte Carlo volume loss of the sphere model in validation runs: 1e6 points (s.e. ~1e-4 here).
const meshing::FidelityOptions kFidelity{1'000'000, 1};

/// Voxel centres of the solid on the section plane, subsampled to about 120 x 120 points.
std::vector<std::array<double, 3>> section_samples(const meshing::VoxelImage& solid, const SectionSpec& section) {
  const int a = section.axis, u = (a + 1) % 3, v = (a + 2) % 3;
  const double position = section.position >= 0 ? section.position : 0.5 * double(solid.dims[a]);
  const std::int64_t layer = std::min<std::int64_t>(solid.dims[a] - 1, std::int64_t(std::floor(position)));
  const std::int64_t stride = std::max<std::int64_t>(1, (std::max(solid.dims[u], solid.dims[v]) + 119) / 120);
  std::vector<std::array<double, 3>> out;
  for (std::int64_t j = 0; j < solid.dims[v]; j += stride)
    for (std::int64_t i = 0; i < solid.dims[u]; i += stride) {
      std::int64_t c[3];
      c[a] = layer, c[u] = i, c[v] = j;
      if (solid.solid(c[0], c[1], c[2])) out.push_back({c[0] + 0.5, c[1] + 0.5, c[2] + 0.5});
    }
  return out;
}

constexpr double kValidationRelativeTolerance = 1e-6;

/// Keys of the module tables that a validate run sets from [loading] and the sample: a case that sets them too
/// would be overridden without a word, so it is refused.
void refuse_keys_the_loading_sets(const CaseDocument& document) {
  for (const auto& [table, keys] : {std::pair{"dem", std::vector<const char*>{"plates", "top_wall", "bottom_wall"}},
                                    std::pair{"fem", std::vector<const char*>{"boundary", "strains"}}}) {
    const toml::table* t = document.table(table);
    if (!t) continue;
    for (const char* key : keys)
      if (t->contains(key))
        throw InputError(fmt::format("{}: {}.{} is set by the validate run ([loading] boundary and strains, the plates at "
                                     "the image box): remove it",
                                     document.path(), table, key));
  }
}

}  // namespace

std::vector<std::array<double, 3>> Sample::evaluation_points() const {
  std::vector<std::array<double, 3>> points;
  for (const ResolvedPoint& p : control_points) points.push_back(p.point.xyz);
  points.insert(points.end(), section_points.begin(), section_points.end());
  return points;
}

PointSeries Sample::control_series(const PointSeries& u) const {
  return PointSeries(u.begin(), u.begin() + std::ptrdiff_t(control_points.size()));
}

PointSeries Sample::section_series(const PointSeries& u) const {
  const auto first = u.begin() + std::ptrdiff_t(control_points.size());
  return PointSeries(first, first + std::ptrdiff_t(section_points.size()));
}

RunCase resolve_case(const ValidateOptions& options) {
#ifdef _OPENMP
  if (options.threads > 0) omp_set_num_threads(options.threads);
#endif
  const std::string resolved_path = options.out_dir + "/case.resolved.toml";
  if (fem::MpiSession::rank() == 0) {
    ensure_directory(options.out_dir);
    write_resolved_case(options.case_path, options.quick, options.overrides, resolved_path);
  }
  fem::on_root_then_share([] {});  // the resolved case exists before any rank reads it
  try {
    // Every table is read and checked before the first model runs: a bad [fem] or [mesh] value is not
    // reported after the whole DEM has run (each reader throws InputError naming its key).
    const CaseDocument document(resolved_path);
    RunCase c;
    static_cast<Case&>(c) = load_case(document);
    // Without a `name`, a case is named by its file: the user's, not the resolved copy read here.
    if (!document.root().contains("name")) c.name = std::filesystem::path(options.case_path).stem().string();
    c.resolved_path = resolved_path;
    refuse_keys_the_loading_sets(document);
    dem::read_dem_table(c.dem, document);
    // The FEM's plate condition (DESIGN.md §5): frictionless walls, or the spheres on the plates held by them.
    c.dem.compression.plates = c.loading.boundary == "clamped" ? dem::Plates::kClamped : dem::Plates::kRoller;
    c.dem.engine.validate();
    c.dem.compression.validate();
    if (c.fracture.enabled && c.dem.compression.record_hold)
      throw InputError(fmt::format("{}: a fracture case loads continuously: set [dem] record_hold = false (a hold at each "
                                   "frame would let the cracks run at a standing plate)",
                                   resolved_path));
    meshing::read_mesh_table(c.mesh, document);
    // The comparison reads displacements to a thousandth of its tolerance at best, so the CG stops at a relative
    // residual of 1e-6 (fem.relative_tolerance overrides): on a 100^3 Berea crop (383k P2 DoFs) the control-point
    // displacements moved by 2e-6 relative against 1e-8, and CG took 77 iterations instead of 113.
    c.fem.solver.relative_tolerance = kValidationRelativeTolerance;
    fem::read_fem_table(document, c.fem, c.fem_vtu);
    c.fem.loading = fem::loading_from_name(c.loading.boundary);
    c.fem.strains.clear();
    for (double s : c.loading.strains)
      if (s > 0) c.fem.strains.push_back(s);
    if (c.fem.strains.empty()) throw InputError("loading.strains needs at least one strain above 0");
    fem::check_problem(c.fem);
    return c;
  } catch (const InputError& e) {
    // The readers name the file they read; the user wrote the case file and the --set values, and a
    // refused case leaves no resolved copy behind.
    const std::string message = in_users_terms(e.what(), resolved_path, options.case_path, options.quick, !options.overrides.empty());
    if (fem::MpiSession::rank() == 0) std::remove(resolved_path.c_str());
    throw InputError(message);
  }
}

void refuse_fracture_case(const RunCase& c, const std::string& mode) {
  if (c.fracture.enabled)
    throw InputError(fmt::format("case {}: {} compares DEM and FEM variants; a fracture case ([fracture]) runs the DEM alone", c.name, mode));
}

nlohmann::json validate_run_info(const ValidateOptions& options, const std::string& resolved_path) {
  nlohmann::json run = run_info();
  run["case_file"] = options.case_path;
  run["resolved_case"] = resolved_path;
  run["overrides"] = options.overrides;
  return run;
}

double control_point_clearance(const RunCase& c) {
  if (c.point_clearance) return *c.point_clearance;
  return c.geometry.source == GeometrySpec::Source::kGenerator ? 0.0 : std::min(c.mesh.facet_distance, kMaxPointClearance);
}

Sample prepare_sample(const RunCase& c) {
  Sample sample;
  meshing::CleanedSolid cleaned = meshing::clean_solid(case_image(c));
  sample.solid = std::move(cleaned.image);
  sample.cleaning = cleaned.report;
  const double clearance = control_point_clearance(c);
  sample.control_points = resolve_points(c.points, sample.solid, clearance);
  sample.section_points = section_samples(sample.solid, c.section);
  for (const ResolvedPoint& p : sample.control_points)
    if (p.moved)
      std::cout << fmt::format("note: point {} ({}, {}, {}) lies {}; moved {:.2f} voxels into the solid (to a voxel {:.3g} from the "
                               "pore; the nearest at least {} from it where one is)\n",
                               p.point.id, p.requested[0], p.requested[1], p.requested[2],
                               p.in_pore ? moved_reason(p) : fmt::format("{} (points.clearance = {:.3g})", moved_reason(p), clearance),
                               p.moved_by, p.depth, kPointDepth);
  return sample;
}

meshing::SphereModelParams case_sphere_model(const Case& c, const Sample& sample, nlohmann::json& report) {
  const auto radius = [](const std::optional<double>& r) { return r ? nlohmann::json(*r) : nlohmann::json(nullptr); };
  if (!c.spheres_auto.enabled) {
    report = {{"auto", false}, {"eps", c.spheres.eps}, {"r_max", radius(c.spheres.r_max)}, {"r_min", radius(c.spheres.r_min)},
              {"reason", "given in the case's [spheres]"}};
    return c.spheres;
  }
  const meshing::AutoSphereChoice choice =
      meshing::choose_sphere_model(sample.solid, c.spheres_auto.spheres_per_solid_voxel, c.spheres.outside);
  nlohmann::json candidates = nlohmann::json::array();
  for (const auto& [r_max, count] : choice.candidates)
    candidates.push_back({{"r_max", r_max > 0 ? nlohmann::json(r_max) : nlohmann::json(nullptr)}, {"spheres", count}});
  report = {{"auto", true},
            {"eps", choice.params.eps},
            {"r_max", radius(choice.params.r_max)},
            {"r_min", radius(choice.params.r_min)},
            {"spheres", choice.spheres},
            {"budget", choice.budget},
            {"spheres_per_solid_voxel", c.spheres_auto.spheres_per_solid_voxel},
            {"candidates", candidates},
            {"reason", choice.within_budget
                           ? fmt::format("the finest R_max whose model stays within the budget of {} spheres (one per {:.3g} solid "
                                         "voxels): the DEM's error falls with the cells' size; eps 1 keeps every centre outside "
                                         "the other spheres, R_min 1 drops single-voxel spheres",
                                         choice.budget, 1.0 / c.spheres_auto.spheres_per_solid_voxel)
                           : fmt::format("even the coarsest model ({} spheres) exceeds the budget of {}: raise "
                                         "spheres.auto_spheres_per_solid_voxel or expect a slow DEM",
                                         choice.spheres, choice.budget)}};
  std::cout << fmt::format("spheres.auto: eps {}, R_max {}, R_min {} ({} spheres, budget {})\n", choice.params.eps,
                           choice.params.r_max ? fmt::format("{}", *choice.params.r_max) : "none", *choice.params.r_min,
                           choice.spheres, choice.budget);
  return choice.params;
}

DemModelRun run_dem_model(const RunCase& c, const meshing::SphereModelParams& params,
                          const Sample& sample, const std::string& out_dir, double modulus_window_end, const DemThreads& threads) {
  DemModelRun outcome;
  outcome.sphere_params = params;
  double t = wall_seconds();
  const meshing::SphereRun spheres = meshing::run_sphere_model(sample.solid, params, kFidelity);
  outcome.spheres_s = wall_seconds() - t;
  outcome.spheres = spheres.spheres.size();
  outcome.model = spheres.spheres;
  outcome.volume_loss = spheres.volume_loss.value;
  outcome.sphere_stats = meshing::sphere_stats_json(sample.solid, params, kFidelity, spheres);
  std::cout << fmt::format("spheres: {} from {} solid voxels (eps {:g}, volume loss {:.4f})\n", spheres.spheres.size(),
                           sample.solid.count_solid(), params.eps, spheres.volume_loss.value);

  t = wall_seconds();
  dem::CompressionRequest request;
  request.spheres = spheres.spheres;
  request.params = c.dem;
  const std::vector<std::array<double, 3>> points = sample.evaluation_points();
  if (request.params.engine.bond_rule == dem::BondRule::kSolidNeck) {
    const meshing::SolidPartition partition = meshing::partition_solid(sample.solid, spheres.spheres);
    request.network = meshing::solid_network(sample.solid, partition);
    outcome.sphere_stats["bond_network"] = meshing::network_report(sample.solid, spheres.spheres, partition, request.network);
    // A point moves with the sphere whose part of the solid holds it (every evaluation point lies in a solid
    // voxel: control points are moved out of the pore, section points are solid voxel centres).
    for (const auto& p : points) {
      std::int64_t v[3];
      for (int a = 0; a < 3; ++a) v[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(p[a])), 0, sample.solid.dims[a] - 1);
      request.control_point_carriers.push_back(partition.owner[sample.solid.index(v[0], v[1], v[2])]);
    }
    if (std::any_of(request.control_point_carriers.begin(), request.control_point_carriers.end(), [](std::int32_t s) { return s < 0; }))
      request.control_point_carriers.clear();  // a point in solid no sphere reaches: the nearest sphere carries it
  }
  // Both models are loaded between the planes z = 0 and z = nz of the image box (DESIGN.md §2, §5);
  // wall contacts present at the start carry no force, so this does not preload the sample.
  request.params.compression.bottom_wall = 0.0;
  request.params.compression.top_wall = double(sample.solid.dims[2]);
  // The modulus over the middle half of the comparison's linear window (the paper's two-point formula).
  // A [dem] modulus window of the case wins.
  const double window = std::min(modulus_window_end, c.loading.strains.back());
  dem::CompressionParams& loading = request.params.compression;
  if (std::isnan(loading.modulus_strain_from) && std::isnan(loading.modulus_strain_to)) {
    loading.modulus_strain_from = 0.25 * window;
    loading.modulus_strain_to = 0.75 * window;
  }
  request.target_strain = c.loading.strains.back();
  for (double s : c.loading.strains)
    if (s > 0) request.record_strains.push_back(s);
  for (const auto& p : points) request.control_points.push_back({p[0], p[1], p[2]});
  request.out_dir = out_dir;
  request.progress = true;
  dem::CompressionRun run(request);
#ifdef _OPENMP
  if (threads.fem_done) {
    omp_set_num_threads(threads.while_fem);
    while (!threads.fem_done->load() && !run.run(256)) {
    }
    omp_set_num_threads(threads.after_fem);
  }
#endif
  run.run();
  if (!out_dir.empty()) run.write_outputs();
  outcome.dem_s = wall_seconds() - t;

  const auto& strains = c.loading.strains;
  outcome.u.assign(request.control_points.size(), std::vector<std::array<double, 3>>(strains.size(), {0, 0, 0}));
  for (const dem::PointRecord& record : run.point_records()) {
    const auto it = std::find_if(strains.begin(), strains.end(), [&](double s) { return std::abs(s - record.strain) < 1e-9; });
    if (it == strains.end()) continue;
    outcome.u[std::size_t(record.point)][std::size_t(it - strains.begin())] = {record.displacement.x, record.displacement.y,
                                                                               record.displacement.z};
  }
  if (run.first_pore_closing_contact()) outcome.pore_closing_strain = run.first_pore_closing_contact()->strain;
  outcome.summary = run.summary();
  outcome.failure = run.failure();
  if (const std::optional<double> modulus = run.modulus().value) outcome.effective_modulus = *modulus;
  outcome.bonds = run.system().bonds().size();
  outcome.steps = run.system().step_count();
  return outcome;
}

nlohmann::json sphere_union_split(const RunCase& c, const Sample& sample, const DemModelRun& dem,
                                  const PointDisplacements& dem_u, const PointDisplacements& fem_u, double window_end) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t = wall_seconds();
  Sample union_sample;
  double overlap = 0;
  try {
    fem::on_root_then_share([&] {
      meshing::CleanedSolid cleaned = meshing::clean_solid(meshing::voxelize_spheres(dem.model, sample.solid.dims));
      union_sample.solid = std::move(cleaned.image);
      union_sample.cleaning = cleaned.report;
      union_sample.control_points = sample.control_points;
      std::size_t both = 0, either = 0;
      for (std::size_t v = 0; v < sample.solid.size(); ++v) {
        both += sample.solid.data[v] && union_sample.solid.data[v];
        either += sample.solid.data[v] || union_sample.solid.data[v];
      }
      overlap = either ? double(both) / double(either) : 0.0;
    });
    const FemModelRun fem = solve_fem_model(c, mesh_sample(union_sample, scaled_mesh_options(c, 1.0)), 0,
                                            union_sample.evaluation_points(), "");
    if (!root) return nullptr;
    const PointDisplacements union_u = control_point_displacements(c, union_sample, fem.u);
    const Metrics geometry = compare(union_u, fem_u, window_end);
    const Metrics network = compare(dem_u, union_u, window_end);
    std::size_t outside = 0;
    for (std::size_t p = 0; p < union_u.ids.size(); ++p) outside += !fem.result.points[p].inside;
    return {{"geometry_rel_rms_uz", geometry.rel_rms_uz},
            {"geometry_pre_contact_rel_rms_uz", geometry.pre_contact_rel_rms_uz},
            {"network_rel_rms_uz", network.rel_rms_uz},
            {"network_pre_contact_rel_rms_uz", network.pre_contact_rel_rms_uz},
            {"union_solid_voxels", union_sample.solid.count_solid()},
            {"union_iou", overlap},
            {"control_points_outside_union", outside},
            {"fem_dofs", fem.result.dofs},
            {"wall_s", wall_seconds() - t},
            {"note", "geometry: the FEM on the union of the spheres against the FEM on the voxel solid; network: the DEM against "
                     "the FEM on the union of its spheres (the same geometry), so what the bonds get wrong"}};
  } catch (const std::runtime_error& e) {  // InputError or RunError, on every rank alike
    if (!root) return nullptr;
    return {{"error", e.what()}};
  }
}

meshing::ImageMeshOptions scaled_mesh_options(const RunCase& c, double scale) {
  meshing::ImageMeshOptions options = c.mesh;
  options.facet_size *= scale;
  options.facet_distance *= scale;
  options.cell_size *= scale;
  if (options.edge_size > 0) options.edge_size *= scale;
  return options;
}

SampleMesh mesh_sample(const Sample& sample, const meshing::ImageMeshOptions& options) {
  SampleMesh out;
  out.options = options;
  fem::on_root_then_share([&] {
    const double t = wall_seconds();
    out.mesh = meshing::mesh_image(sample.solid, options, &out.report);
    out.mesh_s = wall_seconds() - t;
  });
  fem::broadcast_mesh(out.mesh);
  return out;
}

FemModelRun solve_fem_model(const RunCase& c, const SampleMesh& sample_mesh, int degree,
                            std::vector<std::array<double, 3>> points, const std::string& vtu_dir, bool find_self_contact) {
  FemModelRun outcome;
  outcome.mesh_options = sample_mesh.options;
  outcome.mesh_report = sample_mesh.report;
  outcome.mesh_s = sample_mesh.mesh_s;
  const meshing::TetMesh& mesh = sample_mesh.mesh;
  meshing::BoundarySurface surface;
  const std::size_t requested_points = points.size();
  if (find_self_contact && fem::MpiSession::rank() == 0) {
    surface = meshing::boundary_surface(mesh);
    for (std::size_t v : surface.mesh_vertices) points.push_back(mesh.vertices[v]);
  }

  const double t = wall_seconds();
  fem::Problem problem = c.fem;
  if (degree > 0) problem.degree = degree;
  problem.points = std::move(points);
  fem::broadcast_points(problem.points);
  if (c.fem_vtu && !vtu_dir.empty()) problem.vtu_directory = vtu_dir;
  outcome.result = fem::solve(mesh, problem);
  outcome.fem_s = wall_seconds() - t;

  // The FEM solved only the strains above 0; strain 0 is the undeformed state.
  const auto& strains = c.loading.strains;
  if (find_self_contact && fem::MpiSession::rank() == 0) {
    // Linear and displacement-driven: u(e) = e u1 exactly, so the last strain's field gives u1.
    const double t_contact = wall_seconds();
    const double last = outcome.result.strains.back();
    std::vector<std::array<double, 3>> positions, u1;
    for (std::size_t k = requested_points; k < outcome.result.points.size(); ++k) {
      positions.push_back(outcome.result.points[k].point);
      const auto& u = outcome.result.points[k].displacement.back();
      u1.push_back({u[0] / last, u[1] / last, u[2] / last});
    }
    outcome.self_contact = meshing::first_self_contact_strain(surface, positions, u1, strains.back());
    outcome.surface_triangles = surface.triangles.size();
    outcome.self_contact_s = wall_seconds() - t_contact;
  }
  outcome.result.points.resize(requested_points);
  outcome.u.assign(outcome.result.points.size(), std::vector<std::array<double, 3>>(strains.size(), {0, 0, 0}));
  for (std::size_t point = 0; point < outcome.u.size(); ++point)
    for (std::size_t s = 0, k = 0; s < strains.size(); ++s)
      if (strains[s] > 0) outcome.u[point][s] = outcome.result.points[point].displacement[k++];
  return outcome;
}

PointDisplacements control_point_displacements(const Case& c, const Sample& sample, const PointSeries& u) {
  PointDisplacements d;
  d.strains = c.loading.strains;
  for (const ResolvedPoint& p : sample.control_points) {
    d.ids.push_back(p.point.id);
    d.xyz.push_back(p.point.xyz);
  }
  d.u = sample.control_series(u);
  return d;
}

PointDisplacements section_point_displacements(const Case& c, const Sample& sample, const PointSeries& u) {
  PointDisplacements d;
  d.strains = c.loading.strains;
  for (std::size_t q = 0; q < sample.section_points.size(); ++q) {
    d.ids.push_back(fmt::format("S{}", q));
    d.xyz.push_back(sample.section_points[q]);
  }
  d.u = sample.section_series(u);
  return d;
}

double pre_contact_window_end(const Case& c, double dem_contact_strain, double fem_self_contact_strain) {
  // The window in which both models solve the same problem: up to the geometry's predicted contact (the
  // lattices) and never past the FEM's self-contact, beyond which the reference is not physical. Only
  // when neither bounds it does the DEM's first pore-closing contact: in a rock's sphere model sub-voxel
  // throats close almost at once (Berea: strain 0.002), which would leave no window at all.
  double end = -1;
  for (const auto& [pair, strain] : c.geometry.predicted_contact_strain) end = end < 0 ? strain : std::min(end, strain);
  if (fem_self_contact_strain >= 0) end = end < 0 ? fem_self_contact_strain : std::min(end, fem_self_contact_strain);
  return end < 0 ? dem_contact_strain : end;
}

PairError pair_error(const PointDisplacements& coarse, const PointDisplacements& fine, double ratio, double order) {
  const Metrics m = compare(coarse, fine, -1);
  PairError e;
  e.difference_rel_rms_uz = m.rel_rms_uz;
  e.difference_max_abs_uz = m.max_abs_uz;
  const double rp = std::pow(ratio, order);
  e.coarse_rel_rms_uz = m.rel_rms_uz / (1.0 - rp);
  e.coarse_max_abs_uz = m.max_abs_uz / (1.0 - rp);
  e.fine_rel_rms_uz = rp * e.coarse_rel_rms_uz;
  e.fine_max_abs_uz = rp * e.coarse_max_abs_uz;
  return e;
}

std::pair<std::size_t, std::size_t> finest_pair(const std::vector<LevelSize>& levels) {
  std::vector<std::size_t> order(levels.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return levels[a].mesh_scale < levels[b].mesh_scale; });
  return {order[0], order[1]};
}

ReferenceStep next_reference_step(const std::vector<LevelSize>& levels, const PairError& error, double limit, const ReferenceCheck& rc,
                                  int refinements) {
  const auto [fine, coarse] = finest_pair(levels);
  ReferenceStep step;
  // The case's mesh when it is good enough (its ParaView frames then show the reference), else the finest.
  // The case's mesh has an estimate only while it is one of the two finest: once a refinement ran, its
  // estimate is the first pair's, which was above the limit.
  if (coarse == 0 || fine == 0) {
    const bool case_mesh_is_coarse = coarse == 0;
    step.reference_rel_rms_uz = case_mesh_is_coarse ? error.coarse_rel_rms_uz : error.fine_rel_rms_uz;
    step.reference_max_abs_uz = case_mesh_is_coarse ? error.coarse_max_abs_uz : error.fine_max_abs_uz;
    if (limit < 0 || step.reference_rel_rms_uz <= limit) return step;
  }
  step.reference = fine;
  step.reference_rel_rms_uz = error.fine_rel_rms_uz;
  step.reference_max_abs_uz = error.fine_max_abs_uz;
  if (error.fine_rel_rms_uz <= limit) return step;
  // The next meshes' sizes from how the DoFs grew between the two finest, not factor^-3: the mesh sizes are
  // bounds, and where the surface sets them the count grows more slowly (a Berea crop: 1.5x from x1 to
  // x0.67 and 1.9x from x0.67 to x0.45, where factor^-3 predicts 3.3x).
  const double factor = std::min(rc.mesh_scale, 1.0 / rc.mesh_scale);
  const LevelSize &f = levels[fine], &g = levels[coarse];
  const double growth = std::max(1.0, std::pow(f.dofs / g.dofs, std::log(factor) / std::log(f.mesh_scale / g.mesh_scale)));
  // How many more steps of the factor the budget allows, and how many the estimate needs (each divides it by
  // factor^-order). The mesh solved is the one the estimate needs, not every step to it: the meshes between
  // would only be solved to be passed (Richardson holds for any ratio, and a wider pair is less sensitive to
  // the mesh-to-mesh scatter of unstructured meshes). Refinements that cannot end converged are not run.
  int affordable = 0;
  double dofs = f.dofs;
  while (affordable < rc.max_refinements - refinements && dofs * growth <= rc.max_dofs) dofs *= growth, ++affordable;
  int needed = 1;
  while (needed < affordable && error.fine_rel_rms_uz * std::pow(factor, rc.order * needed) > limit) ++needed;
  const double reachable = error.fine_rel_rms_uz * std::pow(factor, rc.order * affordable);
  if (refinements >= rc.max_refinements) {
    step.stopped_by = fmt::format("max_refinements = {} reached", rc.max_refinements);
  } else if (affordable == 0) {
    step.stopped_by = fmt::format("the next mesh (sizes x{:.3g}) would need about {:.3g} DoFs, above max_dofs = {:.3g}",
                                  f.mesh_scale * factor, f.dofs * growth, rc.max_dofs);
  } else if (reachable > limit) {
    step.stopped_by = fmt::format("{} more mesh{} within the budget (to about {:.3g} DoFs) would leave an estimated {:.3g}, above "
                                  "the limit",
                                  affordable, affordable == 1 ? "" : "es", dofs, reachable);
  } else {
    step.refine_steps = needed;
    step.refine_to = f.mesh_scale * std::pow(factor, needed);
  }
  return step;
}

ReferenceSearch search_reference(const RunCase& c, const Sample& sample, FemModelRun first) {
  const ReferenceCheck& rc = c.reference_check;
  ReferenceSearch search;
  search.levels.push_back({1.0, std::move(first)});
  if (rc.mesh_scale <= 0) return search;
  search.checked = true;
  search.limit = c.tolerances.rel_rms_uz >= 0 ? 0.1 * c.tolerances.rel_rms_uz : -1.0;
  const bool root = fem::MpiSession::rank() == 0;
  const auto solve = [&](double scale) {
    if (root) std::cout << fmt::format("reference check: the FEM again with mesh sizes x{:.4g}\n", scale);
    search.levels.push_back(
        {scale, solve_fem_model(c, mesh_sample(sample, scaled_mesh_options(c, scale)), 0,
                                sample.evaluation_points(), "", /*find_self_contact=*/true)});
  };
  const auto displacements = [&](std::size_t level) { return control_point_displacements(c, sample, search.levels[level].fem.u); };
  solve(rc.mesh_scale);
  for (int refinements = 0;;) {
    std::vector<LevelSize> sizes;
    for (const ReferenceLevel& l : search.levels) sizes.push_back({l.mesh_scale, double(l.fem.result.dofs)});
    const auto [fine, coarse] = finest_pair(sizes);
    // The control points are rank 0's (the sample is), so rank 0 decides and every rank follows: a rank that
    // decided alone would leave the others waiting in the next solve (a crash under mpirun, session 22).
    ReferenceStep step;
    if (root) {
      search.error = pair_error(displacements(coarse), displacements(fine), search.levels[fine].mesh_scale / search.levels[coarse].mesh_scale,
                                rc.order);
      step = next_reference_step(sizes, search.error, search.limit, rc, refinements);
    }
    std::vector<double> decision = {double(step.reference), double(step.refine_steps), step.refine_to, step.stopped_by.empty() ? 1.0 : 0.0};
    fem::broadcast_numbers(decision);
    step.reference = static_cast<std::size_t>(decision[0]);
    step.refine_steps = static_cast<int>(decision[1]);
    step.refine_to = decision[2];
    search.reference = step.reference;
    search.reference_rel_rms_uz = step.reference_rel_rms_uz;
    search.reference_max_abs_uz = step.reference_max_abs_uz;
    if (step.refine_steps > 0) {
      solve(step.refine_to);
      refinements += step.refine_steps;
      continue;
    }
    search.stopped_by = step.stopped_by;
    search.converged = decision[3] != 0;
    return search;
  }
}

nlohmann::json to_json(const ReferenceSearch& search, const Case& c) {
  if (!search.checked) return nullptr;
  const ReferenceLevel& reference = search.levels[search.reference];
  nlohmann::json levels = nlohmann::json::array();
  for (const ReferenceLevel& l : search.levels)
    levels.push_back({{"mesh_scale", l.mesh_scale}, {"cells", l.fem.result.cells}, {"dofs", l.fem.result.dofs}, {"wall_s", l.fem.wall_s()}});
  nlohmann::json j = {{"method", fmt::format("P{} on meshes of sizes x{}, Richardson with order {} between the two finest",
                                             reference.fem.result.degree, c.reference_check.mesh_scale, c.reference_check.order)},
                      {"rel_rms_uz", search.reference_rel_rms_uz},
                      {"max_abs_uz", search.reference_max_abs_uz},
                      {"finest_pair_difference_rel_rms_uz", search.error.difference_rel_rms_uz},
                      {"reference_mesh_scale", reference.mesh_scale},
                      {"reference_cells", reference.fem.result.cells},
                      {"reference_dofs", reference.fem.result.dofs},
                      {"levels", levels}};
  if (search.limit >= 0) {
    j["limit"] = search.limit;
    j["converged"] = search.converged;
  }
  if (!search.stopped_by.empty()) j["stopped_by"] = search.stopped_by;
  return j;
}

}  // namespace demfem::validation
