# Yade CohFrict on the bonded FCC peer scene (docs/research/dem-peer-scene.md), the bonded
# counterpart of peer_fcc.lmp: bench/dem_bonded.sh runs it next to `dem_bench fcc-bonded` so the bonded
# throughput claim is a ratio measured in one run, not a figure quoted from notes.
#   yade -n -x bench/dem/yade_bonded_fcc.py [STEPS]       (default 2000; Debian's yade 2023.02a)
# Prints one line
#   yade_particle_steps_per_cpu_s=<rate> spheres=<n> interactions=<m> steps=<N>
# timed with time.process_time() around O.run(N, True) only, then a `yade_info` line for the reader.
#
# Scene (as dem/src/peer_scene.cpp builds it): FCC 22 x 22 x 21 unit cells, R = 1e-3 m, density 2700,
# nearest-neighbour distance 0.999 * 2R (every lattice neighbour overlaps by 0.1 % and is bonded), x/y
# periodic, bottom (001) layer fixed, top layer moving down at 0.05 m/s, fixed dt = 5e-6 s, no local damping.
# Every initial contact becomes a CohFrictPhys with moments (momentRotationLaw); the cohesions are so large
# that nothing breaks, so the run times the bonded law on a constant set of 240,064 interactions.
import math
import sys
import time

from yade import *  # noqa: F401,F403 (O, Vector3, Matrix3, the engine classes; yade's own namespace)
from yade import utils

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
if steps < 1:
    raise SystemExit("steps must be a positive integer")

cells_x, cells_y, cells_z = 22, 22, 21
radius = 1.0e-3
contact_distance = 0.999 * 2.0 * radius
a = math.sqrt(2.0) * contact_distance  # FCC: nearest neighbours along the face diagonals
platen_speed = 0.05
skin = 2e-4  # pair-distance skin of the peer scene

# Stiffnesses chosen to match demfem's bonded pair (Table 1 defaults, stiffness length 2R): a parallel bond
# of E = 2e6 Pa on the section pi R^2 plus its linear group of the same stiffness, k_n = k_s =
# 2 x E pi R^2 / 2R = 6283.2 N/m. Yade's CohFrictPhys has k_n = E_y R for equal spheres and k_s = poisson k_n,
# k_r = alphaKr k_s R^2, k_tw = alphaKtw k_s R^2; demfem's bond has k_bending = k_n R^2 / 4 and
# k_twist = k_s R^2 / 2 of the bond half only, hence 0.125 and 0.25 of the total. The throughput hardly
# depends on these values; they keep the two engines' dynamics alike.
bond_stiffness = 2.0 * 2e6 * math.pi * radius * radius / (2.0 * radius)
huge = 1e12  # Pa; normal and shear cohesion x R^2 = 1e6 N, far above any force of the run

O.periodic = True
# Yade's cell is periodic in z too: make it a cell taller than the lattice plus two unit cells of empty
# space, so no sphere meets an image across z (the platens close by only ~1e-4 m in 2000 steps).
O.cell.hSize = Matrix3(cells_x * a, 0, 0, 0, cells_y * a, 0, 0, 0, (cells_z + 2) * a)

material = O.materials.append(
    CohFrictMat(young=bond_stiffness / radius, poisson=1.0, density=2700, frictionAngle=math.atan(0.577),
                isCohesive=True, normalCohesion=huge, shearCohesion=huge, momentRotationLaw=True,
                alphaKr=0.125, alphaKtw=0.25, etaRoll=-1, etaTwist=-1, label='bonded'))

basis = [(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)]
centres = []
for k in range(cells_z):
    for j in range(cells_y):
        for i in range(cells_x):
            for bx, by, bz in basis:
                centres.append(((i + bx + 0.25) * a, (j + by + 0.25) * a, (k + bz) * a + radius))
top_z = max(c[2] for c in centres)
bottom_ids, top_ids = [], []
for c in centres:
    body_id = O.bodies.append(utils.sphere(c, radius, material=material))
    # Platen spheres are not integrated: all six DOFs blocked, translating with their velocity.
    if c[2] == radius or c[2] == top_z:
        body = O.bodies[body_id]
        body.state.blockedDOFs = 'xyzXYZ'
        if c[2] == top_z:
            body.state.vel = Vector3(0, 0, -platen_speed)
            top_ids.append(body_id)
        else:
            bottom_ids.append(body_id)

O.engines = [
    ForceResetter(),
    # verletDist enlarges every bound, so a pair gains twice it: half the peer scene's pair skin.
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.5 * skin),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom6D()],
        # setCohesionNow bonds the contacts present at the first step only (the lattice neighbours);
        # none form later (second neighbours are 0.41 x 2R apart), and none would be bonded.
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()],
    ),
    NewtonIntegrator(damping=0.0),  # the peer scene has no local damping (CohFrict has no dashpot either)
]
O.dt = 5e-6

# One untimed step creates and bonds the interactions (demfem bonds and evaluates forces before timing too).
O.run(1, True)
real = [i for i in O.interactions if i.isReal]
# CohFrictPhys bonds at the current overlap but keeps k_n x overlap as a preload (unp = 0); demfem's bonds
# are force-free in the state they were made in, so move Yade's reference there too.
for i in real:
    i.phys.unp = i.geom.penetrationDepth
bonded = sum(1 for i in real if i.phys.cohesionBroken is False)

cpu0 = time.process_time()
O.run(steps, True)
cpu = time.process_time() - cpu0

real_after = [i for i in O.interactions if i.isReal]
intact_after = sum(1 for i in real_after if i.phys.cohesionBroken is False)
top_force = sum(O.forces.f(b)[2] for b in top_ids)
print(f"yade_particle_steps_per_cpu_s={len(O.bodies) * steps / cpu:.4g} spheres={len(O.bodies)} "
      f"interactions={len(real)} steps={steps}")
print(f"yade_info bonded={bonded} intact_after={intact_after} interactions_after={len(real_after)} cpu_s={cpu:.3f} "
      f"dt={O.dt:.6g} top_platen_force_N={top_force:.6g} threads={O.numThreads}")
