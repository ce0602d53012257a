// `fem_parallel_probe solve OUT.json` (under mpirun -np N) solves a fixed porous problem and
// writes E_eff and the control-point displacements; `fem_parallel_probe compare A.json B.json`
// checks two such runs agree to the solver tolerance (issue 4: 1 and N ranks agree).
#include <cmath>
#include <cstdio>
#include <string>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/elasticity.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/solid_cleaning.hpp"

namespace {

int solve_and_write(const std::string& out) {
  using namespace demfem;
  meshing::VoxelImage image = meshing::make_image({18, 18, 18});
  for (int k = 0; k < 18; ++k)
    for (int j = 0; j < 18; ++j)
      for (int i = 0; i < 18; ++i) {
        // Two spherical pores and a cylindrical channel: an irregular, non-symmetric solid.
        const double a = std::pow(i + 0.5 - 6, 2) + std::pow(j + 0.5 - 7, 2) + std::pow(k + 0.5 - 9, 2);
        const double b = std::pow(i + 0.5 - 13, 2) + std::pow(j + 0.5 - 12, 2) + std::pow(k + 0.5 - 5, 2);
        const double c = std::pow(i + 0.5 - 12, 2) + std::pow(k + 0.5 - 13, 2);
        image.data[image.index(i, j, k)] = a > 16 && b > 9 && c > 4;
      }
  meshing::ImageMeshOptions options;
  options.facet_size = 2;
  options.facet_distance = 0.35;
  options.cell_size = 2.5;
  const meshing::TetMesh mesh = meshing::mesh_image(meshing::clean_solid(image).image, options);
  fem::Problem problem;
  problem.degree = 2;
  problem.material = {1.0, 0.25};
  problem.strains = {0.01};
  problem.points = {{3, 3, 15}, {15, 2, 9}, {9, 16, 2}, {12.5, 4, 13}};
  const fem::Result r = fem::solve(mesh, problem);
  if (fem::MpiSession::rank() == 0) {
    ensure_directory(out.substr(0, out.find_last_of('/')));
    write_json(out, fem::to_json(r));
  }
  return 0;
}

int compare(const std::string& a_path, const std::string& b_path) {
  const auto a = demfem::read_json(a_path), b = demfem::read_json(b_path);
  if (a.at("ranks") == b.at("ranks")) {
    std::fprintf(stderr, "both runs used %d ranks\n", a.at("ranks").get<int>());
    return 1;
  }
  int failures = 0;
  const double e_a = a.at("E_eff"), e_b = b.at("E_eff");
  // CG stops at a relative residual of 1e-8 with different partitions; E_eff and the
  // displacements then agree to about that.
  if (std::abs(e_a - e_b) > 1e-6 * std::abs(e_a)) {
    std::fprintf(stderr, "E_eff differs: %.12g vs %.12g\n", e_a, e_b);
    ++failures;
  }
  double scale = 0;
  for (const auto& p : a.at("points"))
    for (double u : p.at("u").at(0)) scale = std::max(scale, std::abs(u));
  for (std::size_t i = 0; i < a.at("points").size(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      const double ua = a["points"][i]["u"][0][c], ub = b["points"][i]["u"][0][c];
      if (std::abs(ua - ub) > 1e-6 * scale) {
        std::fprintf(stderr, "point %zu component %zu differs: %.12g vs %.12g\n", i, c, ua, ub);
        ++failures;
      }
    }
  std::printf("np=%d E_eff %.10g, np=%d E_eff %.10g, %d differences\n", a.at("ranks").get<int>(), e_a,
              b.at("ranks").get<int>(), e_b, failures);
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  return demfem::run_guarded("fem_parallel_probe", [&]() -> int {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "compare" && argc == 4) return compare(argv[2], argv[3]);
    if (mode == "solve" && argc == 3) {
      demfem::fem::MpiSession mpi(argc, argv);
      return solve_and_write(argv[2]);
    }
    throw demfem::InputError("usage: fem_parallel_probe solve OUT.json | compare A.json B.json");
  });
}
