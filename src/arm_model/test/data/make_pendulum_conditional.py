"""Writes pendulum_conditional.osim with OpenSim 4.6's own API (the test fixture of
test_conditional_path.py): two bodies on PinJoints about z, one Thelen2003Muscle from the
upper body to the lower one over a ConditionalPathPoint on the upper body that is active for
elbow_angle in [0.6, 1.8] rad.

    python src/arm_model/test/data/make_pendulum_conditional.py OUT.osim
"""
import sys


def main(path):
    import opensim as osim

    m = osim.Model()
    m.setName("pendulum_conditional")
    m.setGravity(osim.Vec3(0, -9.81, 0))
    upper = osim.Body("upper", 2.0, osim.Vec3(0, -0.15, 0), osim.Inertia(0.01, 0.002, 0.01))
    lower = osim.Body("lower", 1.0, osim.Vec3(0, -0.12, 0), osim.Inertia(0.005, 0.001, 0.005))
    m.addBody(upper)
    m.addBody(lower)
    j1 = osim.PinJoint("shoulder", m.getGround(), osim.Vec3(0), osim.Vec3(0), upper,
                       osim.Vec3(0), osim.Vec3(0))
    j2 = osim.PinJoint("elbow", upper, osim.Vec3(0, -0.3, 0), osim.Vec3(0), lower,
                       osim.Vec3(0), osim.Vec3(0))
    for j, name, rng in ((j1, "shoulder_angle", (-1.5, 2.5)), (j2, "elbow_angle", (0.0, 2.4))):
        c = j.updCoordinate()
        c.setName(name)
        c.setRangeMin(rng[0])
        c.setRangeMax(rng[1])
        m.addJoint(j)
    muscle = osim.Thelen2003Muscle("flexor", 400.0, 0.12, 0.15, 0.0)
    muscle.addNewPathPoint("origin", upper, osim.Vec3(0.02, -0.05, 0))
    point = osim.ConditionalPathPoint()
    point.setName("over_elbow")
    point.setParentFrame(upper)
    point.set_location(osim.Vec3(0.03, -0.29, 0))
    point.setCoordinate(j2.getCoordinate())
    point.setRangeMin(0.6)
    point.setRangeMax(1.8)
    muscle.updGeometryPath().updPathPointSet().adoptAndAppend(point)
    muscle.addNewPathPoint("insertion", lower, osim.Vec3(0.02, -0.06, 0))
    m.addForce(muscle)
    m.finalizeConnections()
    m.printToXML(path)


if __name__ == "__main__":
    main(sys.argv[1])
