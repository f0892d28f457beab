"""Write ../../models/H0918v3_spline_knee.xml: the study's model with the thesis's knees, for the controlled run
of the knee (docs/studies/afo_stiffness_pf_weakness.md, "A model difference that can now be removed").

The thesis's patient is "a modified version of the gait10dof18musc model" (001 section 2.1), whose knees are
OpenSim CustomJoints: the knee angle about z, and the tibia's translations along the femur's x and y SIMM splines of
it (the Delp 1990 knee of gait2392; gait10dof18musc, opensim-models 20a888b, and SCONE 1.x's Human0914 have the same
knots). The study runs on SCONE's H0918v3, whose knees are PinJoints at (0, -0.396) in the femur. This script takes
SCONE's H0918v3.osim (../shared/scone, Apache-2.0) and makes each knee such a CustomJoint at (0, 0) in the femur
with gait10dof18musc's splines (at full extension the tibia sits 4.5 mm posterior to and 0.2 mm above the
PinJoint's place), everything else unchanged, and converts it with scone-py's importer (the translations become
slides coupled to the knee angle: docs/models.md, "OpenSim import").

    python make_spline_knee_model.py ../../../../shared/scone/scenarios/Tutorials3/models/H0918v3.osim
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE.parents[1] / "models" / "H0918v3_spline_knee.xml"

#: gait10dof18musc's knee translations: knee angle [rad] -> translation [m] along the femur's x and y
KNEE_X = ((-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178,
           1.52146, 2.0944),
          (-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
           -0.00525))
KNEE_Y = ((-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944),
          (-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396))


def _axis(name: str, coordinate: str, axis: str, spline=None) -> str:
    """A TransformAxis: the coordinate itself (no spline given with a coordinate), a spline of it, or constant 0."""
    if spline is not None:
        x, y = (" ".join(f"{v:g}" for v in values) for values in spline)
        function = f"<SimmSpline><x>{x}</x><y>{y}</y></SimmSpline>"
    elif coordinate:
        function = "<LinearFunction><coefficients>1 0</coefficients></LinearFunction>"
    else:
        function = "<Constant><value>0</value></Constant>"
    return (f'<TransformAxis name="{name}"><coordinates>{coordinate}</coordinates><axis>{axis}</axis>'
            f"<function>{function}</function></TransformAxis>\n")


def spatial_transform(coordinate: str) -> str:
    """A knee's SpatialTransform: rotation about z by the knee angle, translations along x and y its splines."""
    return ("<SpatialTransform>\n" + _axis("rotation1", coordinate, "0 0 1") + _axis("rotation2", "", "0 1 0")
            + _axis("rotation3", "", "1 0 0") + _axis("translation1", coordinate, "1 0 0", KNEE_X)
            + _axis("translation2", coordinate, "0 1 0", KNEE_Y) + _axis("translation3", "", "0 0 1")
            + "</SpatialTransform>\n")


def with_spline_knees(text: str) -> str:
    """H0918v3.osim's text with both knees as CustomJoints on gait10dof18musc's splines, located at the femur's
    origin (the splines hold the offset)."""
    for side in "rl":
        start = text.index(f'<PinJoint name="knee_{side}">')
        end = text.index("</PinJoint>", start) + len("</PinJoint>")
        knee = text[start:end]
        old = "<location_in_parent>0 -0.396 0</location_in_parent>"
        if old not in knee:
            raise SystemExit(f"knee_{side}: expected {old} (H0918v3.osim as SCONE ships it)")
        knee = knee.replace(old, "<location_in_parent>0 0 0</location_in_parent>")
        knee = knee.replace(f'<PinJoint name="knee_{side}">', f'<CustomJoint name="knee_{side}">')
        knee = knee.replace("</PinJoint>", spatial_transform(f"knee_angle_{side}") + "</CustomJoint>")
        text = text[:start] + knee + text[end:]
    return text


HEADER = """<!-- scone-py H0918v3 with spline knees: SCONE's H0918v3 (Apache-2.0; H0918v3.osim of SCONE's Tutorials3)
     with each knee an OpenSim CustomJoint whose tibia translates along gait10dof18musc's SIMM splines of the knee
     angle (the knee of seed 001's thesis model), written by scenarios/studies/afo_stiffness_pf_weakness/
     make_spline_knee_model.py through scone-py's OpenSim importer: the translations are slides coupled to the knee
     angle by equality constraints (quartic fits of the splines; docs/models.md, "OpenSim import"). The controlled
     model of seed 001's knee; H0918v3.xml is the study's own. -->
"""


def main(osim: Path) -> None:
    from scone_py.core.parfile import write_atomic
    from scone_py.model.osim import osim_to_mjcf

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "H0918v3_spline_knee.osim"
        path.write_text(with_spline_knees(osim.read_text()))
        xml, notes = osim_to_mjcf(path)
    for note in notes:
        print("note:", note)
    write_atomic(OUT, HEADER + xml)
    print("wrote", OUT)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
