// .msh import/export through the gmsh API (issue 4: "export to gmsh .msh (via the gmsh API)").
#include <algorithm>
#include <fstream>
#include <map>
#include <string>
#include <unordered_map>

#include <fmt/format.h>
#include <gmsh.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::meshing {
namespace {

// gmsh keeps global state; this scope initialises it quietly (no config files, no terminal
// output) and always finalises, also when gmsh throws.
class GmshSession {
 public:
  GmshSession() {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
  }
  ~GmshSession() { gmsh::finalize(); }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;
};

std::string last_gmsh_error() {
  std::string message;
  try {
    gmsh::logger::getLastError(message);
  } catch (...) {
  }
  return message.empty() ? "unknown gmsh error" : message;
}

constexpr int kGmshTriangle = 2;
constexpr int kGmshTet = 4;

}  // namespace

void write_msh(const std::string& path, const TetMesh& mesh, double msh_version, bool binary) {
  if (mesh.tets.empty()) throw InputError("write_msh: empty mesh");
  try {
    GmshSession session;
    gmsh::model::add("demfem");
    gmsh::option::setNumber("Mesh.MshFileVersion", msh_version);
    gmsh::option::setNumber("Mesh.Binary", binary ? 1 : 0);
    const int volume = gmsh::model::addDiscreteEntity(3);
    std::vector<std::size_t> node_tags(mesh.vertices.size());
    std::vector<double> coords;
    coords.reserve(3 * mesh.vertices.size());
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      node_tags[v] = v + 1;
      coords.insert(coords.end(), mesh.vertices[v].begin(), mesh.vertices[v].end());
    }
    gmsh::model::mesh::addNodes(3, volume, node_tags, coords);
    std::vector<std::size_t> tet_tags(mesh.tets.size()), tet_nodes;
    tet_nodes.reserve(4 * mesh.tets.size());
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
      tet_tags[t] = t + 1;
      for (std::size_t v : mesh.tets[t]) tet_nodes.push_back(v + 1);
    }
    gmsh::model::mesh::addElementsByType(volume, kGmshTet, tet_tags, tet_nodes);
    gmsh::model::setPhysicalName(3, gmsh::model::addPhysicalGroup(3, {volume}, 1), "solid");

    std::map<int, std::vector<std::size_t>> triangles_by_id;
    for (const auto& tri : mesh.boundary)
      for (std::size_t v : tri.vertices) triangles_by_id[tri.id].push_back(v + 1);
    std::size_t next_element = mesh.tets.size() + 1;
    for (const auto& [id, nodes] : triangles_by_id) {
      const int surface = gmsh::model::addDiscreteEntity(2);
      std::vector<std::size_t> tags(nodes.size() / 3);
      for (auto& tag : tags) tag = next_element++;
      gmsh::model::mesh::addElementsByType(surface, kGmshTriangle, tags, nodes);
      gmsh::model::setPhysicalName(2, gmsh::model::addPhysicalGroup(2, {surface}, id + 1), boundary_name(id));
    }
    gmsh::write(path);
  } catch (const InputError&) {
    throw;
  } catch (...) {
    throw InputError(fmt::format("cannot write mesh {}: {}", path, last_gmsh_error()));
  }
}

TetMesh read_msh(const std::string& path, const FinalizeOptions& options, MeshCleanup* cleanup) {
  // gmsh::open only logs a missing file, so check it here for a clear message.
  if (!std::ifstream(path)) throw InputError(fmt::format("cannot read mesh {}: no such file or not readable", path));
  TetMesh mesh;
  try {
    GmshSession session;
    gmsh::open(path);
    std::vector<std::size_t> node_tags;
    std::vector<double> coords, parametric;
    gmsh::model::mesh::getNodes(node_tags, coords, parametric, -1, -1, true, false);
    std::unordered_map<std::size_t, std::size_t> index_of_tag;
    index_of_tag.reserve(node_tags.size());
    // Nodes are listed per entity and may repeat across entities; keep the first occurrence and
    // sort by tag so the vertex order is the file's node order.
    std::vector<std::pair<std::size_t, std::array<double, 3>>> nodes;
    nodes.reserve(node_tags.size());
    for (std::size_t n = 0; n < node_tags.size(); ++n)
      nodes.push_back({node_tags[n], {coords[3 * n], coords[3 * n + 1], coords[3 * n + 2]}});
    std::stable_sort(nodes.begin(), nodes.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [tag, xyz] : nodes)
      if (index_of_tag.emplace(tag, mesh.vertices.size()).second) mesh.vertices.push_back(xyz);

    std::vector<std::size_t> element_tags, element_nodes;
    gmsh::model::mesh::getElementsByType(kGmshTet, element_tags, element_nodes);
    mesh.tets.resize(element_tags.size());
    for (std::size_t t = 0; t < element_tags.size(); ++t)
      for (int c = 0; c < 4; ++c) {
        const auto it = index_of_tag.find(element_nodes[4 * t + static_cast<std::size_t>(c)]);
        if (it == index_of_tag.end()) throw InputError(fmt::format("mesh {}: element refers to a missing node", path));
        mesh.tets[t][static_cast<std::size_t>(c)] = it->second;
      }
  } catch (const InputError&) {
    throw;
  } catch (...) {
    throw InputError(fmt::format("cannot read mesh {}: {}", path, last_gmsh_error()));
  }
  if (mesh.tets.empty()) throw InputError(fmt::format("mesh {}: no linear tetrahedra (gmsh element type 4)", path));
  const MeshCleanup done = finalize_mesh(mesh, options);
  if (cleanup) *cleanup = done;
  return mesh;
}

}  // namespace demfem::meshing
