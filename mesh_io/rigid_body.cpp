#include "mesh_io/rigid_body.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stalkdem::mesh
{

Vec3 VelocitySchedule::at(double t) const
{
    if (time.empty())
        return Vec3::Zero();
    if (t <= time.front())
        return velocity.front();
    if (t >= time.back())
        return velocity.back();
    const auto k =
        static_cast<std::size_t>(std::upper_bound(time.begin(), time.end(), t) - time.begin()) - 1;
    const double s = (t - time[k]) / (time[k + 1] - time[k]);
    return velocity[k] + s * (velocity[k + 1] - velocity[k]);
}

Vec3 VelocitySchedule::displacement(double t) const
{
    if (time.empty())
        return Vec3::Zero();
    // Before the first row the velocity is constant at the first value, from t = 0.
    const double t0 = std::min(time.front(), std::max(t, 0.0));
    Vec3 d = t0 * velocity.front();
    for (std::size_t k = 0; k + 1 < time.size() && time[k] < t; ++k)
    {
        const double hi = std::min(t, time[k + 1]);
        const double lo = std::max(time[k], 0.0);
        if (hi <= lo)
            continue;
        d += (hi - lo) * 0.5 * (at(lo) + at(hi)); // exact for a linear segment
    }
    if (t > time.back())
        d += (t - std::max(time.back(), 0.0)) * velocity.back();
    return d;
}

Vec3 VelocitySchedule::acceleration(double t) const
{
    if (time.size() < 2 || t <= time.front() || t >= time.back())
        return Vec3::Zero();
    const auto k =
        static_cast<std::size_t>(std::upper_bound(time.begin(), time.end(), t) - time.begin()) - 1;
    return (velocity[k + 1] - velocity[k]) / (time[k + 1] - time[k]);
}

namespace
{

Eigen::Matrix3d rotationAbout(const Vec3& axis, double angle)
{
    return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

/// Rotation of a ramped spin: speed omega t / ramp until the ramp ends, then omega.
double rampedAngle(double omega, double ramp, double t)
{
    if (ramp > 0.0 && t < ramp)
        return 0.5 * omega * t * t / ramp;
    return omega * (t - 0.5 * ramp);
}

double rampedOmega(double omega, double ramp, double t)
{
    return (ramp > 0.0 && t < ramp) ? omega * t / ramp : omega;
}

} // namespace

void BodySystem::validate(std::vector<BodySpec>& bodies, std::size_t b)
{
    const std::size_t n = bodies.size();
    BodyMotion& m = bodies[b].motion;
    const std::string& name = bodies[b].name;
    if (m.axis.norm() == 0.0)
        throw std::invalid_argument(fmt::format("body \"{}\": axis must not be zero", name));
    m.axis.normalize();
    if (m.kind != MotionKind::kPivot)
        return;
    if (!(m.mass > 0.0) || !(m.inertia > 0.0))
        throw std::invalid_argument(
            fmt::format("body \"{}\": a pivot needs mass > 0 and moment_of_inertia > 0", name));
    const Vec3 arm = m.center_of_mass - m.axis_point;
    const double perp2 = (arm - arm.dot(m.axis) * m.axis).squaredNorm();
    if (m.inertia < m.mass * perp2 * (1.0 - 1e-12))
        throw std::invalid_argument(fmt::format(
            "body \"{}\": moment_of_inertia {} kg m^2 about the axis is below m d^2 = {} "
            "kg m^2 for the centre of mass at {} m from it (parallel-axis theorem)",
            name, m.inertia, m.mass * perp2, std::sqrt(perp2)));
    if (m.parent < 0)
        return;
    if (static_cast<std::size_t>(m.parent) >= n || m.parent == static_cast<int>(b))
        throw std::invalid_argument(fmt::format("body \"{}\": bad parent index", name));
    const BodyMotion& pm = bodies[m.parent].motion;
    if (pm.kind == MotionKind::kPivot)
        throw std::invalid_argument(
            fmt::format("body \"{}\": the parent \"{}\" must have prescribed motion (fixed, "
                        "translation or rotation), not a pivot",
                        name, bodies[m.parent].name));
    if (pm.kind == MotionKind::kRotation && pm.axis.normalized().cross(m.axis).norm() > 1e-9)
        throw std::invalid_argument(
            fmt::format("body \"{}\": the pivot axis must be parallel to the axis of the "
                        "rotating parent \"{}\" (planar motion)",
                        name, bodies[m.parent].name));
}

BodySystem::BodySystem(std::vector<BodySpec> bodies, const Vec3& gravity)
    : _bodies(std::move(bodies)), _gravity(gravity)
{
    const std::size_t n = _bodies.size();
    for (std::size_t b = 0; b < n; ++b)
        validate(_bodies, b);
    _pose.resize(n);
    _angle.assign(n, 0.0);
    _omega.assign(n, 0.0);
    _alpha.assign(n, 0.0);
    _load.assign(n, BodyLoad{});
    _work.assign(n, 0.0);
    _box.resize(n);
    for (std::size_t b = 0; b < n; ++b)
    {
        _angle[b] = _bodies[b].motion.angle0;
        _omega[b] = _bodies[b].motion.omega0;
        Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
        for (const Vec3& v : _bodies[b].mesh.vertices)
        {
            lo = lo.cwiseMin(v);
            hi = hi.cwiseMax(v);
        }
        for (int c = 0; c < 8; ++c)
            _box[b][c] =
                Vec3(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
    }
    updatePoses(0.0);
}

Pose BodySystem::prescribedPose(std::size_t b, double t) const
{
    const BodyMotion& m = _bodies[b].motion;
    Pose p;
    switch (m.kind)
    {
    case MotionKind::kFixed:
        break;
    case MotionKind::kTranslation:
        p.translation = m.velocity.displacement(t);
        break;
    case MotionKind::kRotation:
        p.rotation = rotationAbout(m.axis, rampedAngle(m.omega, m.ramp_time, t));
        p.translation = m.axis_point - p.rotation * m.axis_point;
        break;
    case MotionKind::kPivot:
    {
        const Pose parent = m.parent >= 0 ? prescribedPose(m.parent, t) : Pose{};
        const Eigen::Matrix3d r = rotationAbout(m.axis, _angle[b]);
        p.rotation = parent.rotation * r;
        p.translation = parent.rotation * (m.axis_point - r * m.axis_point) + parent.translation;
        break;
    }
    }
    return p;
}

void BodySystem::updatePoses(double t)
{
    _time = t;
    for (std::size_t b = 0; b < _bodies.size(); ++b)
        _pose[b] = prescribedPose(b, t);
}

double BodySystem::absoluteOmega(std::size_t b) const
{
    const BodyMotion& m = _bodies[b].motion;
    switch (m.kind)
    {
    case MotionKind::kRotation:
        return rampedOmega(m.omega, m.ramp_time, _time);
    case MotionKind::kPivot:
    {
        if (m.parent < 0 || _bodies[m.parent].motion.kind != MotionKind::kRotation)
            return _omega[b];
        const BodyMotion& pm = _bodies[m.parent].motion;
        return _omega[b] + pm.axis.dot(m.axis) * rampedOmega(pm.omega, pm.ramp_time, _time);
    }
    default:
        return 0.0;
    }
}

Vec3 BodySystem::velocityAt(std::size_t b, const Vec3& x) const
{
    const BodyMotion& m = _bodies[b].motion;
    switch (m.kind)
    {
    case MotionKind::kFixed:
        return Vec3::Zero();
    case MotionKind::kTranslation:
        return m.velocity.at(_time);
    case MotionKind::kRotation:
        return absoluteOmega(b) * m.axis.cross(x - m.axis_point);
    case MotionKind::kPivot:
    {
        const Vec3 pivot = axisPoint(b);
        const Vec3 v_pivot = m.parent >= 0 ? velocityAt(m.parent, pivot) : Vec3::Zero();
        const Vec3 axis = _pose[b].rotation * m.axis; // parallel to the parent's axis
        return v_pivot + absoluteOmega(b) * axis.cross(x - pivot);
    }
    }
    return Vec3::Zero();
}

Vec3 BodySystem::pointAcceleration(std::size_t b, const Vec3& x) const
{
    const BodyMotion& m = _bodies[b].motion;
    if (m.kind == MotionKind::kTranslation)
        return m.velocity.acceleration(_time);
    if (m.kind != MotionKind::kRotation)
        return Vec3::Zero();
    const double w = absoluteOmega(b);
    const double alpha = (m.ramp_time > 0.0 && _time < m.ramp_time) ? m.omega / m.ramp_time : 0.0;
    const Vec3 r = x - m.axis_point;
    return alpha * m.axis.cross(r) + w * m.axis.cross(w * m.axis.cross(r));
}

void BodySystem::kick(double half_dt)
{
    for (std::size_t b = 0; b < _bodies.size(); ++b)
        if (_bodies[b].motion.kind == MotionKind::kPivot)
            _omega[b] += half_dt * _alpha[b];
}

void BodySystem::drift(double dt)
{
    for (std::size_t b = 0; b < _bodies.size(); ++b)
        if (_bodies[b].motion.kind == MotionKind::kPivot)
            _angle[b] += dt * _omega[b];
}

void BodySystem::setLoads(const std::vector<BodyLoad>& loads, double dt)
{
    _load = loads;
    for (std::size_t b = 0; b < _bodies.size(); ++b)
    {
        _work[b] += loads[b].power * dt;
        const BodyMotion& m = _bodies[b].motion;
        if (m.kind != MotionKind::kPivot)
            continue;
        // Planar rigid body on a pivot P with acceleration a_P (Newton-Euler about P):
        //   I_P phi'' = [tau_P + (c - P) x m g - m (c - P) x a_P] . axis
        // phi is absolute; the state is relative to the parent, whose angular acceleration
        // is subtracted.
        const Vec3 pivot = axisPoint(b);
        const Vec3 arm = _pose[b].apply(m.center_of_mass) - pivot;
        const Vec3 axis = _pose[b].rotation * m.axis;
        Vec3 a_pivot = Vec3::Zero();
        double parent_alpha = 0.0;
        if (m.parent >= 0)
        {
            a_pivot = pointAcceleration(m.parent, pivot);
            const BodyMotion& pm = _bodies[m.parent].motion;
            if (pm.kind == MotionKind::kRotation && pm.ramp_time > 0.0 && _time < pm.ramp_time)
                parent_alpha = pm.axis.dot(m.axis) * pm.omega / pm.ramp_time;
        }
        const Vec3 tau = loads[b].torque + arm.cross(m.mass * (_gravity - a_pivot));
        _alpha[b] = tau.dot(axis) / m.inertia - parent_alpha;
    }
}

BodyReport BodySystem::report(std::size_t b) const
{
    const BodySpec& s = _bodies[b];
    const BodyMotion& m = s.motion;
    BodyReport r;
    r.force = _load[b].force;
    r.torque = _load[b].torque;
    const Vec3 axis = _pose[b].rotation * m.axis;
    r.torque_axis = r.torque.dot(axis);
    r.displacement = axisPoint(b) - m.axis_point;
    r.angular_velocity = absoluteOmega(b);
    r.work_on_particles = _work[b];
    if (m.kind == MotionKind::kRotation)
        r.angle = rampedAngle(m.omega, m.ramp_time, _time);
    if (m.kind == MotionKind::kPivot)
    {
        r.angle = _angle[b];
        if (m.parent >= 0 && _bodies[m.parent].motion.kind == MotionKind::kRotation)
        {
            const BodyMotion& pm = _bodies[m.parent].motion;
            r.angle += pm.axis.dot(m.axis) * rampedAngle(pm.omega, pm.ramp_time, _time);
        }
    }
    if (m.mass > 0.0)
    {
        const Vec3 c = _pose[b].apply(m.center_of_mass);
        const Vec3 arm = m.center_of_mass - m.axis_point;
        const double perp2 = (arm - arm.dot(m.axis) * m.axis).squaredNorm();
        const double i_centre = std::max(0.0, m.inertia - m.mass * perp2);
        r.kinetic = 0.5 * m.mass * velocityAt(b, c).squaredNorm() +
                    0.5 * i_centre * r.angular_velocity * r.angular_velocity;
        r.potential = -m.mass * _gravity.dot(c);
    }
    else if (m.inertia > 0.0)
        r.kinetic = 0.5 * m.inertia * r.angular_velocity * r.angular_velocity;
    return r;
}

BodySystem::Dynamics BodySystem::dynamics(std::size_t b) const
{
    return {_angle[b], _omega[b], _alpha[b], _work[b], _load[b]};
}

void BodySystem::setDynamics(const std::vector<Dynamics>& d, double t)
{
    if (d.size() != _bodies.size())
        throw std::invalid_argument(
            fmt::format("expected the state of {} bodies, got {}", _bodies.size(), d.size()));
    for (std::size_t b = 0; b < d.size(); ++b)
    {
        _angle[b] = d[b].angle;
        _omega[b] = d[b].omega;
        _alpha[b] = d[b].alpha;
        _work[b] = d[b].work;
        _load[b] = d[b].load;
    }
    updatePoses(t);
}

double BodySystem::maxDisplacement(std::size_t b, const Pose& from, const Pose& to) const
{
    // The displacement field of a rigid motion is affine in x, so its norm (convex) is largest
    // at a corner of the box.
    double d = 0.0;
    for (const Vec3& c : _box[b])
        d = std::max(d, (to.apply(c) - from.apply(c)).norm());
    return d;
}

} // namespace stalkdem::mesh
