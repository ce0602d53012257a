#pragma once
// Tetrahedral meshes shared by the CGAL image mesher, .msh import/export and the FEM
// (DESIGN.md §5, issue 4). Plain arrays: no CGAL, gmsh or deal.II types in this header.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace demfem::meshing {

/// Boundary ids of the six box faces (deal.II's GridGenerator::hyper_rectangle colorize order)
/// and of every other boundary face (the pore surface). z is the loading axis.
enum BoundaryId : int {
  kBoundaryXMin = 0,
  kBoundaryXMax = 1,
  kBoundaryYMin = 2,
  kBoundaryYMax = 3,
  kBoundaryBottom = 4,  // z = z_min, held by the bottom plate
  kBoundaryTop = 5,     // z = z_max, moved by the top plate
  kBoundaryPore = 6,
};
/// "x_min", ..., "top", "pore_surface".
const char* boundary_name(int id);

struct Box {
  std::array<double, 3> lo{0, 0, 0};
  std::array<double, 3> hi{0, 0, 0};
  double extent(int axis) const { return hi[axis] - lo[axis]; }
};

struct BoundaryTriangle {
  std::array<std::size_t, 3> vertices{};
  int id = kBoundaryPore;
};

/// Linear tetrahedra, positively oriented (det[v1-v0, v2-v0, v3-v0] > 0, the deal.II and gmsh
/// reference orientation), every vertex used, boundary triangles classified against `box`.
struct TetMesh {
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<std::size_t, 4>> tets;
  std::vector<BoundaryTriangle> boundary;  // filled by finalize_mesh
  Box box;                                 // the loading box: its z planes carry the plates
};

/// Bounding box of the vertices (InputError for an empty mesh).
Box bounding_box(const std::vector<std::array<double, 3>>& vertices);

/// Signed volume of tet t (positive for the orientation above).
double signed_volume(const TetMesh& mesh, std::size_t t);

/// Face-connected components: two tets are connected when they share a triangle. Sharing only an
/// edge or a vertex is a hinge (a zero-energy mode), so it does not connect (fem-meshing.md §2).
/// Returns the component of every tet; components are numbered by their first tet.
std::vector<std::size_t> face_connected_components(const TetMesh& mesh, std::size_t& component_count);

/// Boundary triangles (faces of exactly one tet), each classified: a box face id when all three
/// vertices lie within `plane_tolerance` of that box plane, kBoundaryPore otherwise.
std::vector<BoundaryTriangle> classify_boundary(const TetMesh& mesh, double plane_tolerance);

struct MeshCleanup {
  std::size_t flipped_tets = 0;          // negatively oriented tets whose orientation was fixed
  std::size_t snapped_vertices = 0;      // vertices moved onto a box plane (within the tolerance)
  std::size_t removed_slivers = 0;       // nearly flat tets with a boundary face, removed (finalize_mesh)
  double removed_sliver_volume = 0;
  std::size_t removed_unused_vertices = 0;
  std::size_t components = 0;            // face-connected components before filtering
  std::size_t removed_components = 0;    // not touching both loaded planes (issue 4's cleaning rule)
  std::size_t removed_tets = 0;
  double removed_volume = 0;
};
nlohmann::json to_json(const MeshCleanup& cleanup);

struct FinalizeOptions {
  double plane_tolerance = 1e-3;         // voxel units (fem-meshing.md §2: CGAL is ~4e-5 off)
  /// A tet whose shape_quality is at most this is flat: removed when it has a boundary face, refused when not.
  double sliver_quality = 1e-6;
  bool keep_only_spanning_components = true;
};

/// 6 sqrt(2) |V| / l_rms^3 of tet t: 1 for a regular tet, 0 for a flat one (l_rms: the root mean square of its
/// six edge lengths). Scale-free, so one bound serves every mesh size.
double shape_quality(const TetMesh& mesh, std::size_t t);

/// Makes a raw tet soup usable by the FEM: sets mesh.box (if it is empty, to the bounding box),
/// snaps vertices within the tolerance onto the box planes, removes flat tets that have a boundary
/// face (sliver_quality), fixes orientation (InputError for a flat tet inside the solid), drops face-connected components that do not touch both z planes (the same
/// rule as clean_solid; InputError when nothing is left), removes unused vertices and classifies
/// the boundary. Deterministic: the kept tets are put in Morton order of their centroids (locality for
/// the FEM, whose DoF numbering follows the cells), the vertices keep their order.
MeshCleanup finalize_mesh(TetMesh& mesh, const FinalizeOptions& options = {});

struct MeshQuality {
  std::size_t vertices = 0, tets = 0, boundary_triangles = 0;
  double min_dihedral_deg = 0, mean_dihedral_deg = 0, max_dihedral_deg = 0;
  double min_shape_quality = 1;  // smallest shape_quality of any tet
  std::size_t tets_below_5deg = 0;
  double volume = 0, min_tet_volume = 0;
  double top_area = 0, bottom_area = 0;  // area of the triangles on the loaded planes
};
MeshQuality mesh_quality(const TetMesh& mesh);
nlohmann::json to_json(const MeshQuality& quality);

/// gmsh .msh through the gmsh API (MSH 4.1 by default; 2.2 for older readers): one volume entity
/// (physical group 1 "solid") and one surface entity and physical group per boundary id present
/// (physical tag = id + 1, named by boundary_name). Binary by default: gmsh reads it about 5x
/// faster than ASCII (4 s against 24 s at 1.8M tets), which dominated `demfem fem` on large meshes.
void write_msh(const std::string& path, const TetMesh& mesh, double msh_version = 4.1, bool binary = true);
/// Reads the linear tetrahedra (gmsh element type 4) of any .msh version gmsh reads, then
/// finalize_mesh with keep_only_spanning_components as given (boundary ids are recomputed from
/// the geometry, so a user mesh needs no physical groups). InputError on any failure.
TetMesh read_msh(const std::string& path, const FinalizeOptions& options, MeshCleanup* cleanup = nullptr);

/// ParaView .vtu: tets (cell data "component") and boundary triangles (cell data "boundary_id",
/// -1 on tets).
void write_mesh_vtu(const std::string& path, const TetMesh& mesh);

}  // namespace demfem::meshing
