// Our LBM permeability beside Palabos (issue 16): the same body-force-driven Stokes flow through a binary
// image, solved with Palabos 1.5 (Debian libplb-dev) so that demfem's k and time per step can be read next to
// an independent, widely used code. Driven by bench/properties/palabos.sh, which compiles and runs it.
//
//   palabos_permeability IMAGE NX NY NZ
//
// IMAGE: headerless uint8, x fastest, then y, then z; 0 = pore, anything else = solid.
// Model: D3Q19 (descriptors::ForcedD3Q19Descriptor, one force vector per cell), BGK with tau = 1 and Guo's
// forcing (GuoExternalForceBGKdynamics), body force g = 1e-6 along x, periodic in x. The image is padded with
// one solid layer on each y and z side, so the four side faces are bounce-back walls (y and z are not
// periodic). Every solid voxel and the padding carry Palabos's BounceBack dynamics (full-way, node based: the
// wall sits near halfway between a solid and a fluid node; with BGK exactly so only at one tau, near 0.93, so
// at tau 1 the walls sit slightly inside the solid and k comes out a little high). Start at rest, density 1.
// Every 100 steps k = nu <u_x> / g, nu = (tau - 1/2)/3, <u_x> the mean x velocity over every voxel of the
// original image (solid voxels count 0, the padding is excluded), i.e. the superficial (Darcy) k in voxel^2.
// Stop when |k - k_prev| / k < 1e-6 over 100 steps, or after 200000 steps. Only the stepping is timed.
// Prints one JSON line: {"k", "steps", "seconds", "cells" (= NX NY NZ), "mlups" (= cells steps / seconds / 1e6),
// "converged"}; exit status 0 if converged, 3 if not, 2 on bad arguments.
//
// Build (the Debian library is built with MPI, so PLB_MPI_PARALLEL must be defined to match its ABI; Palabos 1.5
// uses std::auto_ptr, hence C++14, and Eigen):
//   g++ -O3 -march=native -std=c++14 -DPLB_MPI_PARALLEL -Wno-deprecated-declarations -I/usr/include/palabos \
//       -I/usr/include/eigen3 $(mpicxx --showme:compile) palabos_permeability.cpp -o palabos_permeability \
//       -lplb -ltinyxml $(mpicxx --showme:link)
// Run single-process (no mpirun): one core.

#include "palabos3D.h"
// The Debian library holds no explicit template instantiations, so the template definitions are compiled
// here. Not via palabos3D.hh: its multiGrid/coarseGridProcessors3D.hh calls vector::assign with three
// arguments, which current libstdc++ rejects; only the modules this program uses are included.
#include "parallelism/headers3D.hh"
#include "latticeBoltzmann/headers3D.hh"
#include "core/headers3D.hh"
#include "basicDynamics/headers3D.hh"
#include "atomicBlock/headers3D.hh"
#include "multiBlock/headers3D.hh"
#include "dataProcessors/headers3D.hh"
#include "coProcessors/headers3D.hh"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <vector>

using namespace plb;

typedef double T;
#define DESCRIPTOR descriptors::ForcedD3Q19Descriptor

namespace {

// True on the lattice nodes that get bounce-back: the solid voxels of the image and the one-node padding on
// the y and z sides. Called with absolute lattice coordinates, envelope included (x may be -1 or NX there,
// wrapped since x is periodic; y or z beyond the padded box count as solid).
class SolidNodes : public DomainFunctional3D {
public:
    SolidNodes(std::vector<std::uint8_t> const* image, plint nx, plint ny, plint nz)
        : image_(image), nx_(nx), ny_(ny), nz_(nz) { }
    virtual bool operator()(plint iX, plint iY, plint iZ) const {
        plint const x = ((iX % nx_) + nx_) % nx_;
        plint const y = iY - 1, z = iZ - 1;
        if (y < 0 || y >= ny_ || z < 0 || z >= nz_) return true;
        return (*image_)[x + nx_ * (y + ny_ * z)] != 0;
    }
    virtual SolidNodes* clone() const { return new SolidNodes(*this); }
private:
    std::vector<std::uint8_t> const* image_;  // owned by main, outlives the lattice set-up
    plint nx_, ny_, nz_;
};

}  // namespace

int main(int argc, char* argv[]) {
    plbInit(&argc, &argv);
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s IMAGE NX NY NZ   (raw uint8, x fastest, 0 = pore, else solid)\n", argv[0]);
        return 2;
    }
    plint const nx = std::atol(argv[2]), ny = std::atol(argv[3]), nz = std::atol(argv[4]);
    if (nx < 1 || ny < 1 || nz < 1) {
        std::fprintf(stderr, "dims must be positive\n");
        return 2;
    }
    std::ifstream in(argv[1], std::ios::binary);
    std::vector<std::uint8_t> image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
        std::fprintf(stderr, "cannot read %s\n", argv[1]);
        return 2;
    }
    if (static_cast<plint>(image.size()) != nx * ny * nz) {
        std::fprintf(stderr, "%s holds %zu bytes, dims say %ld\n", argv[1], image.size(), (long)(nx * ny * nz));
        return 2;
    }

    T const tau = 1.0, omega = 1.0 / tau, nu = (tau - 0.5) / 3.0, g = 1e-6;
    plint const checkEvery = 100, maxSteps = 200000;
    T const tolerance = 1e-6;

    // Padded lattice: x as the image (periodic), one bounce-back layer on each y and z side.
    MultiBlockLattice3D<T, DESCRIPTOR> lattice(nx, ny + 2, nz + 2,
                                               new GuoExternalForceBGKdynamics<T, DESCRIPTOR>(omega));
    lattice.periodicity().toggle(0, true);
    lattice.periodicity().toggle(1, false);
    lattice.periodicity().toggle(2, false);
    lattice.toggleInternalStatistics(false);  // the run never reads Palabos's per-step energy/density statistics
    Box3D const all = lattice.getBoundingBox();
    defineDynamics(lattice, all, new SolidNodes(&image, nx, ny, nz), new BounceBack<T, DESCRIPTOR>((T)1));
    // The force vector is stored in every cell; only the Guo (fluid) dynamics read it.
    setExternalVector(lattice, all, DESCRIPTOR<T>::ExternalField::forceBeginsAt, Array<T, 3>(g, (T)0, (T)0));
    initializeAtEquilibrium(lattice, all, (T)1, Array<T, 3>((T)0, (T)0, (T)0));
    lattice.initialize();

    // The original image inside the padded lattice.
    Box3D const original(0, nx - 1, 1, ny, 1, nz);
    // <u_x> over the original image. computeVelocityComponent calls each cell's Dynamics::computeVelocity:
    // for the forced dynamics that is ExternalForceDynamics::computeVelocity (basicDynamics/
    // externalForceDynamics.hh), u = j / rho + F / 2, i.e. it DOES include the half-force shift (the
    // second-order-accurate Guo velocity); for BounceBack (core/dynamics.hh) it is zero, so solid voxels count 0.
    auto meanUx = [&]() {
        return computeAverage(*computeVelocityComponent(lattice, original, 0));
    };

    T k = 0, kPrev = 0;
    plint steps = 0;
    bool converged = false;
    double seconds = 0;
    while (steps < maxSteps) {
        auto const t0 = std::chrono::steady_clock::now();
        for (plint i = 0; i < checkEvery; ++i) lattice.collideAndStream();
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        steps += checkEvery;
        kPrev = k;
        k = nu * meanUx() / g;
        if (!std::isfinite(k)) break;
        if (k > 0 && kPrev > 0 && std::fabs(k - kPrev) / k < tolerance) {
            converged = true;
            break;
        }
    }

    double const cells = static_cast<double>(nx) * ny * nz;
    if (global::mpi().isMainProcessor()) {
        std::printf("{\"k\": %.10g, \"steps\": %ld, \"seconds\": %.6g, \"cells\": %.0f, \"mlups\": %.6g, "
                    "\"converged\": %s}\n",
                    k, (long)steps, seconds, cells, cells * steps / seconds / 1e6, converged ? "true" : "false");
    }
    return converged ? 0 : 3;
}
