// CGAL Mesh_3 on a voxel image (issue 4). The only translation unit that includes CGAL: it takes
// 1.5-2 min to compile (fem-meshing.md §0), so nothing else lives here.
//
// Why a labelling *function* rather than CGAL's labelled Image_3 domain: CGAL places voxel i at
// coordinate i, so an image domain spans the voxel centres and loses half a voxel on every face
// (fem-meshing.md §1 note 2). Here the solid indicator is interpolated trilinearly between voxel
// centres (i + 0.5), extended to the faces by its edge values, and everything outside the box
// [0,n]^3 gets its own label, so the box faces are surface patches of their own and the mesh box
// is exactly the DEM box [0,n] (DESIGN.md §2).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_domain_with_polyline_features_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/Random.h>
#include <CGAL/assertions_behaviour.h>
#include <CGAL/version_macros.h>
#include <CGAL/exude_mesh_3.h>
#include <CGAL/make_mesh_3.h>
#include <CGAL/perturb_mesh_3.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/meshing/image_mesher.hpp"

namespace demfem::meshing {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using LabelDomain = CGAL::Labeled_mesh_domain_3<Kernel>;
using Domain = CGAL::Mesh_domain_with_polyline_features_3<LabelDomain>;
using Triangulation = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using Complex = CGAL::Mesh_complex_3_in_triangulation_3<Triangulation, Domain::Corner_index, Domain::Curve_index>;
using Criteria = CGAL::Mesh_criteria_3<Triangulation>;
using Polyline = std::vector<Point>;

constexpr int kLabelPore = 0;
constexpr int kLabelSolid = 1;
constexpr int kLabelOutsideBox = 2;  // a label of its own: box faces are patch (1,2), pores (0,1)
constexpr double kIso = 0.5;         // solid where the interpolated indicator is >= 1/2
constexpr unsigned kMeshAttempts = 3;  // seeds tried at each size before the sizes are halved
constexpr double kVolumeTolerance = 0.03;    // |mesh volume / field_volume - 1| a usable mesh keeps
constexpr double kSmallestSizeScale = 1.0 / 32;  // the finest sizes tried: five halvings of the case's

// Solid indicator at voxel centres, optionally Gaussian-smoothed (separable, edge-clamped).
struct IndicatorField {
  std::array<std::int64_t, 3> n{};
  std::vector<float> value;  // x fastest, like VoxelImage

  float at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    i = std::clamp<std::int64_t>(i, 0, n[0] - 1);
    j = std::clamp<std::int64_t>(j, 0, n[1] - 1);
    k = std::clamp<std::int64_t>(k, 0, n[2] - 1);
    return value[static_cast<std::size_t>(i + n[0] * (j + n[1] * k))];
  }

  // Trilinear interpolation with voxel centres at i + 0.5; constant beyond the outer centres.
  double interpolate(double x, double y, double z) const {
    const double c[3] = {x - 0.5, y - 0.5, z - 0.5};
    std::int64_t base[3];
    double frac[3];
    for (int a = 0; a < 3; ++a) {
      const double u = std::clamp(c[a], 0.0, static_cast<double>(n[a] - 1));
      base[a] = std::min<std::int64_t>(static_cast<std::int64_t>(std::floor(u)), std::max<std::int64_t>(n[a] - 2, 0));
      frac[a] = u - static_cast<double>(base[a]);
    }
    double sum = 0;
    for (int corner = 0; corner < 8; ++corner) {
      double w = 1;
      std::int64_t idx[3];
      for (int a = 0; a < 3; ++a) {
        const bool upper = (corner >> a) & 1;
        w *= upper ? frac[a] : 1 - frac[a];
        idx[a] = base[a] + upper;
      }
      if (w != 0) sum += w * at(idx[0], idx[1], idx[2]);
    }
    return sum;
  }
};

/// Volume of the region the mesher meshes, {interpolated indicator >= 1/2}: what a fine mesh converges to (for
/// thin features less than the voxel count: a 2 x 2 voxel column's corners are cut, 0.88 of its voxels). A
/// voxel whose 27 neighbours' values all lie on one side of 1/2 is wholly in or out (trilinear interpolation is a
/// convex combination of them); the others are sampled at 4^3 points.
double field_volume(const IndicatorField& field) {
  constexpr int kSamples = 4;
  double volume = 0;
  for (std::int64_t k = 0; k < field.n[2]; ++k)
    for (std::int64_t j = 0; j < field.n[1]; ++j)
      for (std::int64_t i = 0; i < field.n[0]; ++i) {
        bool any_in = false, any_out = false;
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) (field.at(i + di, j + dj, k + dk) >= kIso ? any_in : any_out) = true;
        if (!any_out) {
          volume += 1;
        } else if (any_in) {
          int inside = 0;
          for (int c = 0; c < kSamples; ++c)
            for (int b = 0; b < kSamples; ++b)
              for (int a = 0; a < kSamples; ++a)
                inside += field.interpolate(double(i) + (a + 0.5) / kSamples, double(j) + (b + 0.5) / kSamples,
                                            double(k) + (c + 0.5) / kSamples) >= kIso;
          volume += double(inside) / (kSamples * kSamples * kSamples);
        }
      }
  return volume;
}

IndicatorField make_field(const VoxelImage& image, double sigma) {
  IndicatorField field;
  field.n = image.dims;
  field.value.assign(image.data.begin(), image.data.end());
  for (auto& v : field.value) v = v != 0 ? 1.0f : 0.0f;
  if (sigma <= 0) return field;
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> kernel(static_cast<std::size_t>(2 * radius + 1));
  double total = 0;
  for (int r = -radius; r <= radius; ++r) total += kernel[static_cast<std::size_t>(r + radius)] = std::exp(-0.5 * r * r / (sigma * sigma));
  for (auto& k : kernel) k /= total;
  std::vector<float> out(field.value.size());
  for (int axis = 0; axis < 3; ++axis) {
    const std::int64_t stride = axis == 0 ? 1 : (axis == 1 ? field.n[0] : field.n[0] * field.n[1]);
    for (std::int64_t k = 0; k < field.n[2]; ++k)
      for (std::int64_t j = 0; j < field.n[1]; ++j)
        for (std::int64_t i = 0; i < field.n[0]; ++i) {
          const std::int64_t pos[3] = {i, j, k};
          const std::int64_t v = i + field.n[0] * (j + field.n[1] * k);
          double s = 0;
          for (int r = -radius; r <= radius; ++r) {
            const std::int64_t q = std::clamp<std::int64_t>(pos[axis] + r, 0, field.n[axis] - 1);
            s += kernel[static_cast<std::size_t>(r + radius)] * field.value[static_cast<std::size_t>(v + (q - pos[axis]) * stride)];
          }
          out[static_cast<std::size_t>(v)] = static_cast<float>(s);
        }
    field.value.swap(out);
  }
  return field;
}

// Position of the iso crossing between two samples (u0, g0) and (u1, g1). The same expression is
// used for a box edge and for the face contours ending on it, so their end points coincide exactly.
double crossing(double u0, double u1, double g0, double g1) { return u0 + (kIso - g0) / (g1 - g0) * (u1 - u0); }

// Sample positions along an axis of n voxels: the face 0, the voxel centres, the face n.
std::vector<double> sample_positions(std::int64_t n) {
  std::vector<double> u(static_cast<std::size_t>(n + 2));
  u[0] = 0;
  for (std::int64_t a = 1; a <= n; ++a) u[static_cast<std::size_t>(a)] = static_cast<double>(a) - 0.5;
  u[static_cast<std::size_t>(n + 1)] = static_cast<double>(n);
  return u;
}

// Feature curves to protect (fem-meshing.md §1 note 5): the 12 box edges where they are solid,
// and on each box face the contour where the solid meets the pores (marching squares of the face
// layer; saddles resolved by the cell-centre value, as bilinear interpolation does).
std::vector<Polyline> box_feature_polylines(const IndicatorField& field) {
  std::vector<Polyline> polylines;
  const auto to_point = [](int a, int b, int c, double pa, double ub, double vc) {
    double xyz[3];
    xyz[a] = pa;
    xyz[b] = ub;
    xyz[c] = vc;
    return Point(xyz[0], xyz[1], xyz[2]);
  };
  // Box edges: run along axis e; the other axes sit at their lo/hi planes.
  for (int e = 0; e < 3; ++e) {
    const int b = (e + 1) % 3, c = (e + 2) % 3;
    const auto u = sample_positions(field.n[e]);
    for (int sb = 0; sb < 2; ++sb)
      for (int sc = 0; sc < 2; ++sc) {
        const std::int64_t ib = sb ? field.n[b] - 1 : 0, ic = sc ? field.n[c] - 1 : 0;
        const double pb = sb ? static_cast<double>(field.n[b]) : 0.0, pc = sc ? static_cast<double>(field.n[c]) : 0.0;
        const auto g = [&](std::size_t s) {
          std::int64_t idx[3];
          idx[e] = static_cast<std::int64_t>(s) - 1;
          idx[b] = ib;
          idx[c] = ic;
          return static_cast<double>(field.at(idx[0], idx[1], idx[2]));
        };
        double start = 0;
        bool inside = g(0) >= kIso;
        for (std::size_t s = 0; s + 1 < u.size(); ++s) {
          const bool next = g(s + 1) >= kIso;
          if (next == inside) continue;
          const double x = crossing(u[s], u[s + 1], g(s), g(s + 1));
          if (inside) polylines.push_back({to_point(e, b, c, start, pb, pc), to_point(e, b, c, x, pb, pc)});
          start = x;
          inside = next;
        }
        if (inside) polylines.push_back({to_point(e, b, c, start, pb, pc), to_point(e, b, c, u.back(), pb, pc)});
      }
  }
  // Face contours: face normal along axis a at side s; face grid axes b < c.
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      const int b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
      const std::int64_t layer = side ? field.n[a] - 1 : 0;
      const double plane = side ? static_cast<double>(field.n[a]) : 0.0;
      const auto ub = sample_positions(field.n[b]), vc = sample_positions(field.n[c]);
      const std::size_t nb = ub.size(), ncs = vc.size();
      std::vector<double> g(nb * ncs);
      for (std::size_t q = 0; q < ncs; ++q)
        for (std::size_t p = 0; p < nb; ++p) {
          std::int64_t idx[3];
          idx[a] = layer;
          idx[b] = static_cast<std::int64_t>(p) - 1;
          idx[c] = static_cast<std::int64_t>(q) - 1;
          g[p + nb * q] = field.at(idx[0], idx[1], idx[2]);
        }
      const auto G = [&](std::size_t p, std::size_t q) { return g[p + nb * q]; };
      // Grid edge ids: 2*(p + nb*q) + 0 for (p,q)-(p+1,q), + 1 for (p,q)-(p,q+1).
      const auto edge_point = [&](std::size_t id) {
        const std::size_t node = id / 2, p = node % nb, q = node / nb;
        if (id % 2 == 0) return to_point(a, b, c, plane, crossing(ub[p], ub[p + 1], G(p, q), G(p + 1, q)), vc[q]);
        return to_point(a, b, c, plane, ub[p], crossing(vc[q], vc[q + 1], G(p, q), G(p, q + 1)));
      };
      std::unordered_map<std::size_t, std::vector<std::size_t>> links;  // edge id -> linked edge ids
      for (std::size_t q = 0; q + 1 < ncs; ++q)
        for (std::size_t p = 0; p + 1 < nb; ++p) {
          const double c0 = G(p, q), c1 = G(p + 1, q), c2 = G(p + 1, q + 1), c3 = G(p, q + 1);
          const int index = (c0 >= kIso) | (c1 >= kIso) << 1 | (c2 >= kIso) << 2 | (c3 >= kIso) << 3;
          if (index == 0 || index == 15) continue;
          const std::size_t e0 = 2 * (p + nb * q), e1 = 2 * (p + 1 + nb * q) + 1, e2 = 2 * (p + nb * (q + 1)),
                            e3 = 2 * (p + nb * q) + 1;
          const bool solid_centre = (c0 + c1 + c2 + c3) / 4 >= kIso;
          std::vector<std::pair<std::size_t, std::size_t>> segments;
          switch (index) {
            case 1: case 14: segments = {{e3, e0}}; break;
            case 2: case 13: segments = {{e0, e1}}; break;
            case 3: case 12: segments = {{e3, e1}}; break;
            case 4: case 11: segments = {{e1, e2}}; break;
            case 6: case 9: segments = {{e0, e2}}; break;
            case 7: case 8: segments = {{e2, e3}}; break;
            case 5:  // c0, c2 solid
              segments = solid_centre ? std::vector<std::pair<std::size_t, std::size_t>>{{e0, e1}, {e2, e3}}
                                      : std::vector<std::pair<std::size_t, std::size_t>>{{e3, e0}, {e1, e2}};
              break;
            case 10:  // c1, c3 solid
              segments = solid_centre ? std::vector<std::pair<std::size_t, std::size_t>>{{e3, e0}, {e1, e2}}
                                      : std::vector<std::pair<std::size_t, std::size_t>>{{e0, e1}, {e2, e3}};
              break;
            default: break;
          }
          for (const auto& [s, t] : segments) {
            links[s].push_back(t);
            links[t].push_back(s);
          }
        }
      // Chain segments into polylines: open chains from their (border) end points first, then
      // closed loops; iterate in sorted id order so the result is deterministic.
      std::vector<std::size_t> ids;
      ids.reserve(links.size());
      for (const auto& entry : links) ids.push_back(entry.first);
      std::sort(ids.begin(), ids.end());
      std::unordered_map<std::size_t, bool> used;
      const auto walk = [&](std::size_t first) {
        Polyline line{edge_point(first)};
        used[first] = true;
        std::size_t previous = first, current = first;
        for (;;) {
          std::size_t next = previous;
          bool found = false;
          for (std::size_t candidate : links[current])
            if (!used[candidate] || (candidate == first && candidate != previous && line.size() > 2)) {
              next = candidate;
              found = true;
              break;
            }
          if (!found) break;
          line.push_back(edge_point(next));
          if (next == first) break;  // closed loop
          used[next] = true;
          previous = current;
          current = next;
        }
        polylines.push_back(std::move(line));
      };
      for (std::size_t id : ids)
        if (!used[id] && links[id].size() == 1) walk(id);
      for (std::size_t id : ids)
        if (!used[id]) walk(id);
    }
  return polylines;
}

void check_options(const ImageMeshOptions& o) {
  require_positive("facet_size", o.facet_size);
  require_positive("facet_distance", o.facet_distance);
  require_positive("cell_size", o.cell_size);
  require_positive("facet_angle", o.facet_angle_deg);
  if (o.facet_angle_deg > 30) throw InputError("facet_angle must be <= 30 degrees (CGAL's termination bound)");
  if (!(o.cell_radius_edge_ratio >= 2)) throw InputError("cell_radius_edge_ratio must be >= 2 (CGAL's termination bound)");
  require_non_negative("edge_size", o.edge_size);
  require_non_negative("smoothing_sigma", o.smoothing_sigma);
  require_non_negative("sliver_bound", o.sliver_bound_deg);
  require_positive("optimiser_time_limit", o.optimiser_time_limit_s);
}

}  // namespace

nlohmann::json to_json(const ImageMeshOptions& o) {
  return {{"facet_size", o.facet_size},
          {"facet_distance", o.facet_distance},
          {"facet_angle_deg", o.facet_angle_deg},
          {"cell_size", o.cell_size},
          {"cell_radius_edge_ratio", o.cell_radius_edge_ratio},
          {"protect_box_features", o.protect_box_features},
          {"edge_size", o.edge_size > 0 ? o.edge_size : o.facet_size},
          {"smoothing_sigma", o.smoothing_sigma},
          {"perturb", o.perturb},
          {"exude", o.exude},
          {"sliver_bound_deg", o.sliver_bound_deg},
          {"optimiser_time_limit_s", o.optimiser_time_limit_s},
          {"seed", o.seed},
          {"plane_tolerance", o.plane_tolerance}};
}

nlohmann::json to_json(const ImageMeshReport& r) {
  return {{"cleanup", to_json(r.cleanup)},
          {"quality", to_json(r.quality)},
          {"protected_polylines", r.protected_polylines},
          {"seed", r.seed},
          {"attempts", r.attempts},
          {"size_scale", r.size_scale},
          {"voxel_volume", r.voxel_volume},
          {"volume_ratio", r.volume_ratio},
          {"field_volume", r.field_volume},
          {"refine_s", r.refine_s},
          {"perturb_s", r.perturb_s},
          {"exude_s", r.exude_s},
          {"export_s", r.export_s},
          {"wall_s", r.wall_s}};
}

std::string cgal_version() { return CGAL_VERSION_STR; }

namespace {

/// One Mesh_3 run with the random generator seeded by `seed`, exported and finalized (timings into report).
/// CGAL prints each warning as ten lines on stderr; while a mesh is made, the first warning's explanation is kept
/// instead and reported, in one line, with the failure it leads to (issue 14).
class CgalWarnings {
 public:
  CgalWarnings() : previous_(CGAL::set_warning_handler(&CgalWarnings::record)) { first().clear(); }
  ~CgalWarnings() { CGAL::set_warning_handler(previous_); }
  CgalWarnings(const CgalWarnings&) = delete;
  CgalWarnings& operator=(const CgalWarnings&) = delete;
  static std::string& first() {
    static std::string text;
    return text;
  }

 private:
  static void record(const char*, const char* expression, const char*, int, const char* explanation) {
    if (!first().empty()) return;
    const std::string text = explanation && *explanation ? explanation : (expression ? expression : "");
    first() = text.substr(0, text.find('\n'));
  }
  CGAL::Failure_function previous_;
};

TetMesh mesh_once(const IndicatorField& field, const ImageMeshOptions& options, unsigned seed, ImageMeshReport& report) {
  const CgalWarnings warnings;
  const double nx = static_cast<double>(field.n[0]), ny = static_cast<double>(field.n[1]), nz = static_cast<double>(field.n[2]);
  const auto label = [&field, nx, ny, nz](const Point& p) -> int {
    const double x = p.x(), y = p.y(), z = p.z();
    if (x < 0 || y < 0 || z < 0 || x > nx || y > ny || z > nz) return kLabelOutsideBox;
    return field.interpolate(x, y, z) >= kIso ? kLabelSolid : kLabelPore;
  };
  // Same seed, same mesh: the domain's ray shooting and the optimisers draw from these.
  CGAL::Random domain_random(seed);
  CGAL::get_default_random() = CGAL::Random(seed);
  const CGAL::Bbox_3 bbox(-1, -1, -1, nx + 1, ny + 1, nz + 1);
  Domain domain(LabelDomain::Fct(label), bbox, 1e-6, [](int l) { return l != kLabelSolid; }, &domain_random);

  std::vector<Polyline> polylines;
  if (options.protect_box_features) {
    polylines = box_feature_polylines(field);
    domain.add_features(polylines.begin(), polylines.end());
  }
  report.protected_polylines = polylines.size();

  namespace params = CGAL::parameters;
  const double edge_size = options.edge_size > 0 ? options.edge_size : options.facet_size;
  const Criteria criteria(params::edge_size = edge_size, params::facet_angle = options.facet_angle_deg,
                          params::facet_size = options.facet_size, params::facet_distance = options.facet_distance,
                          params::cell_radius_edge_ratio = options.cell_radius_edge_ratio,
                          params::cell_size = options.cell_size);
  double t = wall_seconds();
  Complex c3t3 = options.protect_box_features
                     ? CGAL::make_mesh_3<Complex>(domain, criteria, params::features(domain), params::no_perturb(), params::no_exude())
                     : CGAL::make_mesh_3<Complex>(domain, criteria, params::no_features(), params::no_perturb(), params::no_exude());
  report.refine_s += wall_seconds() - t;
  // Raw Mesh_3 slivers reach 0.1 deg; perturb + exude with a 5 deg bound is cheap and a bound is
  // essential (sliver_bound 0 runs to the time limit) (fem-meshing.md §1 note 3).
  if (options.perturb) {
    t = wall_seconds();
    CGAL::perturb_mesh_3(c3t3, domain, params::sliver_bound = options.sliver_bound_deg,
                         params::time_limit = options.optimiser_time_limit_s);
    report.perturb_s += wall_seconds() - t;
  }
  if (options.exude) {
    t = wall_seconds();
    CGAL::exude_mesh_3(c3t3, params::sliver_bound = options.sliver_bound_deg, params::time_limit = options.optimiser_time_limit_s);
    report.exude_s += wall_seconds() - t;
  }

  // Own export (fem-meshing.md §2: deal.II's converter drops boundary data and copies unused
  // vertices): only vertices of cells in the complex, numbered by first use.
  t = wall_seconds();
  TetMesh mesh;
  mesh.box.hi = {nx, ny, nz};
  std::map<Triangulation::Vertex_handle, std::size_t> index;
  const auto& tr = c3t3.triangulation();
  for (auto cell = c3t3.cells_in_complex_begin(); cell != c3t3.cells_in_complex_end(); ++cell) {
    std::array<std::size_t, 4> tet{};
    for (int v = 0; v < 4; ++v) {
      const auto handle = cell->vertex(v);
      const auto [it, inserted] = index.emplace(handle, mesh.vertices.size());
      if (inserted) {
        const auto& p = tr.point(handle);
        mesh.vertices.push_back({p.x(), p.y(), p.z()});
      }
      tet[static_cast<std::size_t>(v)] = it->second;
    }
    mesh.tets.push_back(tet);
  }
  if (mesh.tets.empty())
    throw InputError("mesh: CGAL Mesh_3 produced no tetrahedra" +
                     (CgalWarnings::first().empty() ? std::string() : " (CGAL: " + CgalWarnings::first() + ")"));
  FinalizeOptions finalize;
  finalize.plane_tolerance = options.plane_tolerance;
  report.cleanup = finalize_mesh(mesh, finalize);
  report.export_s += wall_seconds() - t;
  return mesh;
}

// Mesh_3 refines until every tet meets the criteria, however many that takes: a size far below the voxel
// would grow until the machine runs out of memory. A lower bound on the count, from the solid volume over a
// regular tet of circumradius cell_size (0.513 R^3) and the voxel surface over a triangle of circumradius
// facet_size (1.30 R^2; a facet_distance d caps the facet near unit curvature at sqrt(8 d)), times the
// ~0.6 KB a tet of a finished mesh took here (berea_icl_100: 105k tets at 250 MB, 466k at 470 MB; the real
// counts were 2.4-4.4x the bound), is checked against the physical memory before CGAL starts.
void check_mesh_fits_in_memory(const VoxelImage& image, std::size_t solid, const ImageMeshOptions& o) {
  std::size_t faces = 0;  // voxel faces between solid and pore (the box faces do not count)
  for (std::int64_t k = 0; k < image.dims[2]; ++k)
    for (std::int64_t j = 0; j < image.dims[1]; ++j)
      for (std::int64_t i = 0; i < image.dims[0]; ++i) {
        const bool here = image.solid(i, j, k);
        faces += (i + 1 < image.dims[0] && here != image.solid(i + 1, j, k)) +
                 (j + 1 < image.dims[1] && here != image.solid(i, j + 1, k)) +
                 (k + 1 < image.dims[2] && here != image.solid(i, j, k + 1));
      }
  const double facet = std::min(o.facet_size, std::sqrt(8.0 * o.facet_distance));
  const double tets = std::max(static_cast<double>(solid) / (0.513 * std::pow(o.cell_size, 3)),
                               static_cast<double>(faces) / (1.30 * facet * facet));
  const double bytes = 600.0 * tets;
  const double memory = physical_memory_bytes();
  if (bytes > memory)
    throw InputError(fmt::format("mesh: cell_size {:g}, facet_size {:g} and facet_distance {:g} need an estimated {:.3g} "
                                 "tetrahedra ({:.3g} GB) on {} solid voxels, more than this machine's {:.3g} GB; raise them",
                                 o.cell_size, o.facet_size, o.facet_distance, tets, bytes / 1e9, solid, memory / 1e9));
}

}  // namespace

TetMesh mesh_image(const VoxelImage& image, const ImageMeshOptions& options, ImageMeshReport* report_out) {
  check_options(options);
  if (image.size() == 0 || image.data.size() != image.size()) throw InputError("mesh: image data does not match its dimensions");
  const std::size_t solid = image.count_solid();
  if (solid == 0) throw InputError("mesh: the image has no solid voxel");
  check_mesh_fits_in_memory(image, solid, options);
  ImageMeshReport report;
  report.voxel_volume = static_cast<double>(solid);
  const double t_start = wall_seconds();
  const IndicatorField field = make_field(image, options.smoothing_sigma);

  // The image is valid here, so a mesh the FEM cannot use is the mesher's failure, not the user's (exit 3).
  // A flat tet enclosed by others (finalize_mesh removes those on the boundary) depends on where the
  // refinement happened to put its points: the next seeds mesh the same solid with other points. And a mesh
  // must hold the solid: its volume within kVolumeTolerance of the region it meshes (field_volume; the shipped
  // cases and the rocks' crops are within 1 %). Where the sizes are too coarse for the solid (a column thinner
  // than the facet size meshes short, or not at all) every size is halved and the solid meshed again.
  report.field_volume = field_volume(field);
  TetMesh mesh;
  for (double scale = 1.0;; scale *= 0.5) {
    ImageMeshOptions sized = options;
    for (double* size : {&sized.facet_size, &sized.facet_distance, &sized.cell_size, &sized.edge_size}) *size *= scale;
    if (scale < 1.0) {
      try {
        check_mesh_fits_in_memory(image, solid, sized);
      } catch (const InputError& e) {
        throw RunError(fmt::format("mesh: the solid needs finer sizes than the case's, and {}", e.what()));
      }
    }
    report.size_scale = scale;
    std::string failure;
    for (unsigned attempt = 0; attempt < kMeshAttempts; ++attempt) {
      report.seed = options.seed + attempt;
      report.attempts += 1;
      try {
        mesh = mesh_once(field, sized, report.seed, report);
        failure.clear();
        break;
      } catch (const InputError& e) {
        failure = e.what();
        std::cerr << fmt::format("mesh: seed {}: {}; meshing again with seed {}\n", report.seed, failure, report.seed + 1);
      }
    }
    if (failure.empty()) report.quality = mesh_quality(mesh);
    const double ratio = failure.empty() ? report.quality.volume / report.field_volume : 0.0;
    if (failure.empty() && std::abs(ratio - 1.0) <= kVolumeTolerance) break;
    const std::string what =
        failure.empty() ? fmt::format("the mesh holds {:.3f} of the volume inside the solid's surface", ratio) : failure;
    if (scale <= kSmallestSizeScale)
      throw RunError(fmt::format("{} (sizes down to x{:g} of facet_size {:g}, each with the seeds {}..{})", what, scale,
                                 options.facet_size, options.seed, options.seed + kMeshAttempts - 1));
    std::cerr << fmt::format("mesh: {} at sizes x{:g}; meshing again at x{:g}\n", what, scale, 0.5 * scale);
  }
  report.volume_ratio = report.quality.volume / report.voxel_volume;
  report.wall_s = wall_seconds() - t_start;
  if (report_out) *report_out = report;
  return mesh;
}

}  // namespace demfem::meshing
