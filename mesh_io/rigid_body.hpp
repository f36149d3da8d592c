#pragma once
/// \file
/// Rigid bodies made of triangle meshes, and their motion: fixed; prescribed translation
/// (piecewise-linear velocity in time); prescribed rotation about an axis with a linear ramp
/// to a target speed; and free rotation about an axis (a pivot) driven by contact torque and
/// gravity, whose pivot may ride on a prescribed parent body (a hammer on a rotor pin).
///
/// Meshes are given in their position at t = 0 (the reference frame); a body's pose maps the
/// reference frame to the world at the current time, x = R x_ref + t.

#include "mesh_io/triangle_mesh.hpp"

#include <Eigen/Core>

#include <array>

#include <string>
#include <vector>

namespace stalkdem::mesh
{

/// Velocity as a piecewise-linear function of time through (time[k], velocity[k]); held at the
/// first and last value outside the table. One row is a constant velocity.
struct VelocitySchedule
{
    std::vector<double> time;   ///< s, strictly increasing
    std::vector<Vec3> velocity; ///< m/s
    Vec3 at(double t) const;
    /// Displacement from 0 to t, the exact integral of at() (piecewise quadratic).
    Vec3 displacement(double t) const;
    Vec3 acceleration(double t) const;
};

enum class MotionKind
{
    kFixed,
    kTranslation, ///< VelocitySchedule
    kRotation,    ///< about axis_point/axis at omega, reached linearly over ramp_time
    kPivot,       ///< free rotation about axis_point/axis; pivot carried by `parent`
};

struct BodyMotion
{
    MotionKind kind = MotionKind::kFixed;
    VelocitySchedule velocity;
    Vec3 axis_point = Vec3::Zero(); ///< m, a point on the axis (reference frame)
    Vec3 axis = Vec3::UnitZ();      ///< unit; positive rotation is right-handed about it
    double omega = 0;               ///< rad/s, rotation target
    double ramp_time = 0;           ///< s
    // Pivot: rigid-body data about the axis.
    double mass = 0;                    ///< kg
    double inertia = 0;                 ///< kg m^2, about the axis through axis_point
    Vec3 center_of_mass = Vec3::Zero(); ///< m, reference frame
    double angle0 = 0;                  ///< rad, initial angle relative to the reference mesh
    double omega0 = 0;                  ///< rad/s, initial angular velocity (relative)
    int parent = -1;                    ///< index of a prescribed body carrying the pivot
};

struct Pose
{
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Vec3 translation = Vec3::Zero();
    Vec3 apply(const Vec3& x) const { return rotation * x + translation; }
    Vec3 inverse(const Vec3& x) const { return rotation.transpose() * (x - translation); }
};

struct BodySpec
{
    std::string name;
    TriangleMesh mesh; ///< all meshes of the body, merged (reference frame, m)
    int material = 0;
    double youngs_modulus = 0, poisson_ratio = 0; ///< of the material, for the contact
    BodyMotion motion;
};

/// Loads on one body from the particles during one force evaluation, in world coordinates.
struct BodyLoad
{
    Vec3 force = Vec3::Zero();  ///< N, on the body
    Vec3 torque = Vec3::Zero(); ///< N m, about the body's axis point (current position)
    double power = 0;           ///< W, rate of work done by the body on the particles
};

/// What the time series reports per body.
struct BodyReport
{
    Vec3 force = Vec3::Zero(), torque = Vec3::Zero();
    double torque_axis = 0;                 ///< N m, torque component along the axis
    Vec3 displacement = Vec3::Zero();       ///< m, of the axis point (or origin) since t = 0
    double angle = 0, angular_velocity = 0; ///< rad, rad/s about the axis (absolute)
    double kinetic = 0, potential = 0;      ///< J (pivot bodies; 0 when no mass is known)
    double work_on_particles = 0;           ///< J, cumulative
};

/// All bodies of a run: poses at the current time and the pivots' state, advanced in step with
/// the particles' velocity Verlet (kick, drift, loads, kick).
class BodySystem
{
  public:
    BodySystem() = default;
    /// Checks the motions (validate()); throws std::invalid_argument naming the body.
    BodySystem(std::vector<BodySpec> bodies, const Vec3& gravity);

    /// Checks body b's motion against the bodies before it (pivot data, parent) and normalises
    /// its axis; throws std::invalid_argument naming the body.
    static void validate(std::vector<BodySpec>& bodies, std::size_t b);

    std::size_t size() const { return _bodies.size(); }
    const BodySpec& spec(std::size_t b) const { return _bodies[b]; }
    const Pose& pose(std::size_t b) const { return _pose[b]; }
    /// Velocity of the body's material point now at world position x.
    Vec3 velocityAt(std::size_t b, const Vec3& x) const;

    /// Poses at time t (prescribed motion exact, pivots from their current angle).
    void updatePoses(double t);
    /// Half kick of the pivots' angular velocity with the last acceleration.
    void kick(double half_dt);
    /// Advances the pivots' angles by dt at their current angular velocity.
    void drift(double dt);
    /// Stores this evaluation's loads and derives the pivots' angular accelerations; adds the
    /// work of the loads over `dt` to the tallies.
    void setLoads(const std::vector<BodyLoad>& loads, double dt);

    BodyReport report(std::size_t b) const;

    /// The evolving state of body b (for checkpoints): pivot angle, rate, acceleration, the
    /// last loads and the work done.
    struct Dynamics
    {
        double angle = 0, omega = 0, alpha = 0, work = 0;
        BodyLoad load;
    };
    Dynamics dynamics(std::size_t b) const;
    /// Restores the states of all bodies at time t (poses follow).
    void setDynamics(const std::vector<Dynamics>& d, double t);
    /// Largest distance any point of body b's bounding box moved between two poses.
    double maxDisplacement(std::size_t b, const Pose& from, const Pose& to) const;

  private:
    Pose prescribedPose(std::size_t b, double t) const;
    Vec3 axisPoint(std::size_t b) const { return _pose[b].apply(_bodies[b].motion.axis_point); }
    double absoluteOmega(std::size_t b) const;
    Vec3 pointAcceleration(std::size_t b, const Vec3& x) const;

    std::vector<BodySpec> _bodies;
    Vec3 _gravity = Vec3::Zero();
    double _time = 0;
    std::vector<Pose> _pose;
    std::vector<double> _angle, _omega, _alpha; ///< pivots: relative angle, rate, acceleration
    std::vector<BodyLoad> _load;
    std::vector<double> _work;
    std::vector<std::array<Vec3, 8>> _box; ///< reference bounding-box corners
};

} // namespace stalkdem::mesh
