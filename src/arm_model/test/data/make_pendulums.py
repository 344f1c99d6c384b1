"""Writes the fixtures of test_path_points.py with OpenSim 4.6's own API: two bodies on
PinJoints about z, one Thelen2003Muscle from the upper body to the lower one over a point on
the upper body that is

  pendulum_conditional.osim  a ConditionalPathPoint, active for elbow_angle in [0.6, 1.8] rad;
  pendulum_moving.osim       a MovingPathPoint: x a SimmSpline of elbow_angle through five
                             points, y a LinearFunction of it, z a Constant.

    python src/arm_model/test/data/make_pendulums.py DIR
"""
import sys


def main(directory):
    for kind in ("conditional", "moving"):
        pendulum(kind).printToXML(f"{directory}/pendulum_{kind}.osim")


def pendulum(kind):
    import opensim as osim

    m = osim.Model()
    m.setName(f"pendulum_{kind}")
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
    if kind == "conditional":
        point = osim.ConditionalPathPoint()
        point.set_location(osim.Vec3(0.03, -0.29, 0))
        point.setCoordinate(j2.getCoordinate())
        point.setRangeMin(0.6)
        point.setRangeMax(1.8)
    else:
        point = osim.MovingPathPoint()
        spline = osim.SimmSpline()
        for a, v in ((0.0, 0.02), (0.5, 0.028), (1.0, 0.035), (1.6, 0.04), (2.4, 0.037)):
            spline.addPoint(a, v)
        point.set_x_location(spline)
        point.set_y_location(osim.LinearFunction(0.01, -0.3))
        point.set_z_location(osim.Constant(0.0))
        for set_coordinate in (point.setXCoordinate, point.setYCoordinate,
                               point.setZCoordinate):
            set_coordinate(j2.getCoordinate())
    point.setName("over_elbow")
    point.setParentFrame(upper)
    muscle.updGeometryPath().updPathPointSet().adoptAndAppend(point)
    muscle.addNewPathPoint("insertion", lower, osim.Vec3(0.02, -0.06, 0))
    m.addForce(muscle)
    m.finalizeConnections()
    return m


if __name__ == "__main__":
    main(sys.argv[1])
