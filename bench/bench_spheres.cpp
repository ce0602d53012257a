// Sphere-model speed (issue 2 targets: 100^3 at ε = 0.9 in <= 0.2 s, 200^3 in <= 2 s, cost
// linear in voxel count, <= 100 bytes per voxel). Prints medians over repeated runs of each
// stage and the peak resident memory of a process that built only that model.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/meshing/distance_map.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/sphere_model.hpp"

using namespace demfem;
using namespace demfem::meshing;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  return run_guarded("bench_spheres", [&]() -> int {
    if (argc < 3) throw InputError("usage: bench_spheres IMAGE.raw N [eps] [repeats] [r_max]");
    const std::int64_t n = std::stoll(argv[2]);
    SphereModelParams params;
    params.eps = argc > 3 ? std::stod(argv[3]) : 0.9;
    const int repeats = argc > 4 ? std::stoi(argv[4]) : 5;
    if (argc > 5) params.r_max = std::stod(argv[5]);
    ReadOptions options;
    options.dims = Dims{n, n, n};
    const VoxelImage image = read_image(argv[1], options);
    struct rusage before {};
    getrusage(RUSAGE_SELF, &before);
    std::vector<double> edt_s, model_s;
    std::size_t kept = 0;
    for (int r = 0; r < repeats; ++r) {
      const double t0 = wall_seconds();
      const auto d2 = squared_distance_map(image, params.outside);
      const double t1 = wall_seconds();
      const SphereModel model = build_sphere_model(image, params);
      const double t2 = wall_seconds();
      edt_s.push_back(t1 - t0);
      model_s.push_back(t2 - t1);
      kept = model.kept.size();
    }
    struct rusage after {};
    getrusage(RUSAGE_SELF, &after);
    const double voxels = double(image.size());
    const double peak_bytes = double(after.ru_maxrss) * 1024.0;
    std::printf("%lld^3 eps %.2f: %zu solid -> %zu spheres | distance map median %.4f s | whole model median %.4f s"
                " (%.1f ns/voxel) | peak RSS %.1f MB (%.1f B/voxel, image itself 1 B/voxel)\n",
                static_cast<long long>(n), params.eps, image.count_solid(), kept, median(edt_s), median(model_s),
                1e9 * median(model_s) / voxels, peak_bytes / 1e6, peak_bytes / voxels);
    return 0;
  });
}
