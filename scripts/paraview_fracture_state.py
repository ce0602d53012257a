# ParaView state of a `validate` fracture run (issue 18, paper §4.4, Fig. 23): `validate` copies this file into
# the run's folder as fracture_state.py with the path of its dem/dem.pvd filled in. Open it in ParaView with
# File > Load State (a Python state file), or `paraview --state=fracture_state.py`; `pvpython fracture_state.py
# OUT.png` renders the last frame to OUT.png instead. The spheres are drawn at their radii and coloured by the
# fragment they belong to (0 the largest, -1 debris: clusters of intact bonds below dem.fragment_share), the broken
# bonds as lines coloured by how they broke (bond_state 1 tension, 2 shear; PFC's pb_state codes); the frames are
# the run's frame strains on the time axis.
import sys

from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetAnimationScene, GetColorTransferFunction, Glyph, PVDReader,
                             Render, ResetCamera, SaveScreenshot, Show, Threshold)

DEM_PVD = "@DEM_PVD@"

frames = PVDReader(registrationName="dem.pvd", FileName=DEM_PVD)
view = GetActiveViewOrCreate("RenderView")

spheres = Glyph(registrationName="spheres by fragment", Input=frames, GlyphType="Sphere")
spheres.ScaleArray = ["POINTS", "radius"]
spheres.ScaleFactor = 2.0  # the sphere glyph's radius is 0.5
spheres.GlyphMode = "All Points"
sphere_display = Show(spheres, view)
ColorBy(sphere_display, ("POINTS", "fragment"))
sphere_display.SetScalarBarVisibility(view, True)
sphere_display.Opacity = 0.4

broken = Threshold(registrationName="broken bonds (1 tension, 2 shear)", Input=frames)
broken.Scalars = ["CELLS", "bond_state"]
broken.LowerThreshold = 1
broken.UpperThreshold = 2
bond_display = Show(broken, view)
ColorBy(bond_display, ("CELLS", "bond_state"))
bond_display.LineWidth = 3.0
bond_display.SetScalarBarVisibility(view, True)
bond_colours = GetColorTransferFunction("bond_state")
bond_colours.ApplyPreset("Rainbow Uniform", True)
bond_colours.RescaleTransferFunction(1.0, 2.0)

scene = GetAnimationScene()
scene.UpdateAnimationUsingDataTimeSteps()
scene.AnimationTime = frames.TimestepValues[-1]
sphere_display.RescaleTransferFunctionToDataRangeOverTime()  # the fragments appear as the run breaks the sample
view.ResetActiveCameraToNegativeY()  # from the side, the loading axis z up
view.CameraViewUp = [0.0, 0.0, 1.0]
ResetCamera(view)
Render(view)
if len(sys.argv) > 1 and sys.argv[1].endswith(".png"):
    SaveScreenshot(sys.argv[1], view, ImageResolution=[1200, 900])
