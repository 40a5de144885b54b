"""Dumps the Pinocchio model of a URDF (free-flyer root) as plain text for
pinocchio_bench.cpp, which rebuilds the identical model in C++ (the pip wheel ships no
urdfdom headers for the C++ URDF parser). One line per joint:
name type parent  R(9, row-major) p(3)  axis(3)  mass com(3) I(6: xx xy xz yy yz zz)."""

import sys

import pinocchio as pin

model = pin.buildModelFromUrdf(sys.argv[1], pin.JointModelFreeFlyer())
for j in range(1, model.njoints):
    jm = model.joints[j]
    t = jm.shortname().replace("JointModel", "")
    axis = [0.0, 0.0, 0.0]
    if "Unaligned" in t:
        axis = list(jm.extract().axis)
    pl = model.jointPlacements[j]
    ine = model.inertias[j]
    i = ine.inertia
    vals = [model.names[j], t, str(model.parents[j])]
    vals += [repr(float(x)) for x in pl.rotation.reshape(-1)] + [repr(float(x)) for x in pl.translation]
    vals += [repr(float(x)) for x in axis]
    vals += [repr(float(ine.mass))] + [repr(float(x)) for x in ine.lever]
    vals += [repr(float(x)) for x in (i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2])]
    print(" ".join(vals))
