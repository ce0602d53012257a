// bench/dem: throughput of the DEM engine. Not a test: figures are printed, not asserted.
//   dem_bench sc|fcc [steps]          the peer scene of docs/research/dem-peer-scene.md
//   dem_bench sc-hertz [steps]        the SC peer scene with Hertz-Mindlin contacts (peer_sc_hertz.liggghts)
//   dem_bench fcc-bonded [steps]      the FCC peer scene with a parallel bond on every lattice contact
//                                     (Table 1 defaults), Yade's bench/dem/yade_bonded_fcc.py scene
//   dem_bench bonded SPHERES.csv [steps]   uniaxial compression of a bonded sphere model, Table 1 defaults
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/peer_scene.hpp"

namespace {

double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

long parse_steps(const char* text) {
  const long steps = std::strtol(text, nullptr, 10);
  if (steps < 1) throw demfem::InputError("steps must be a positive integer");
  return steps;
}

/// Times `advance(steps)` and prints the rates.
template <class Advance>
void report(const std::string& scene, const demfem::dem::DemSystem& system, long steps, Advance advance) {
  const double cpu0 = cpu_seconds(), wall0 = demfem::wall_seconds();
  advance(steps);
  const double cpu = cpu_seconds() - cpu0, wall = demfem::wall_seconds() - wall0;
  const double particle_steps = static_cast<double>(system.particles().size()) * static_cast<double>(steps);
  std::printf("scene=%s spheres=%zu bonds=%zu steps=%ld threads=%d dt=%.6g stable_dt=%.6g\n", scene.c_str(),
              system.particles().size(), system.bonds().size(), steps, demfem::run_info()["openmp_threads"].get<int>(),
              system.time_step(), system.stable_time_step());
  std::printf("cpu_s=%.3f wall_s=%.3f particle_steps_per_cpu_s=%.4g particle_steps_per_wall_s=%.4g\n", cpu, wall,
              particle_steps / cpu, particle_steps / wall);
}

}  // namespace

int main(int argc, char** argv) {
  return demfem::run_guarded("dem_bench", [&]() -> int {
    const std::string scene = argc > 1 ? argv[1] : "";
    if (scene == "sc" || scene == "sc-hertz" || scene == "fcc" || scene == "fcc-bonded") {
      const auto lattice = scene.rfind("sc", 0) == 0 ? demfem::dem::PeerLattice::kSimpleCubic
                                                     : demfem::dem::PeerLattice::kFaceCentredCubic;
      const bool bonded = scene == "fcc-bonded";
      const long steps = argc > 2 ? parse_steps(argv[2]) : 2000;
      demfem::dem::PeerSceneSpec spec = demfem::dem::peer_scene_spec(lattice, bonded);
      spec.hertz = scene == "sc-hertz";
      // `peer-dt`: the peers' own 5e-6 s whatever the engine's estimate (bench/dem/stable_step.sh).
      const bool peer_dt = argc > 3 && std::string(argv[3]) == "peer-dt";
      if (peer_dt) spec.time_step = 5e-6, spec.time_step_beyond_estimate = true;
      demfem::dem::PeerScene peer = demfem::dem::make_peer_scene(spec);
      report(scene, *peer.system, steps, [&](long n) {
        for (long s = 0; s < n; ++s) peer.system->step();
      });
      std::printf("top_platen_force_N=%.7f neighbour_rebuilds=%lld\n", demfem::dem::top_platen_force(peer),
                  static_cast<long long>(peer.system->neighbour_rebuilds()));
      if (bonded) {
        const demfem::dem::InteractionCounts counts = peer.system->counts();
        std::printf("bonds_intact=%zu bonds_broken=%zu contacts=%zu\n", counts.bonds_intact, counts.bonds_broken,
                    counts.contacts);
      }
      // The peers' fixed step (dem-peer-scene.md) when the engine would refuse it: say so, the run used its own.
      constexpr double kPeerTimeStep = 5e-6;
      if (!peer_dt && lattice == demfem::dem::PeerLattice::kFaceCentredCubic && peer.system->stable_time_step() < kPeerTimeStep)
        std::printf("note: the peers' dt %.6g s exceeds the stable limit %.6g s; ran at the engine's own dt %.6g s\n",
                    kPeerTimeStep, peer.system->stable_time_step(), peer.system->time_step());
      return demfem::kExitOk;
    }
    if (scene == "bonded" && argc > 2) {
      demfem::dem::CompressionRequest request;
      request.spheres = demfem::read_spheres_csv(argv[2]);
      request.target_strain = 0.01;
      const long steps = argc > 3 ? parse_steps(argv[3]) : 2000;
      demfem::dem::CompressionRun run(request);
      report(scene, run.system(), steps, [&](long n) { run.run(n); });
      std::printf("strain=%.6g stress_zz=%.6g bonds_broken=%zu\n", run.strain(), run.rows().back().stress_zz,
                  run.system().counts().bonds_broken);
      return demfem::kExitOk;
    }
    std::fprintf(stderr, "usage: dem_bench sc|sc-hertz|fcc|fcc-bonded [steps [peer-dt]] | dem_bench bonded SPHERES.csv [steps]\n");
    return demfem::kExitBadInput;
  });
}
