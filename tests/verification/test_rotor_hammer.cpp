// A hammer swinging freely on the pin of a rotor turning at constant speed (mesh_io's pivot
// with a rotating parent). In the rotor frame the centrifugal field acts on the hammer like
// gravity g_eff = Omega^2 R on a pendulum (torque about the pin: m Omega^2 (c - P) x P; the
// Coriolis torque about the pin vanishes for planar motion), so the hammer swings about the
// radial direction with the exact large-amplitude pendulum period
//   T = 4 sqrt(I_P / (m Omega^2 R d)) K(sin(theta0 / 2))
// (R: pin radius, d: pin to centre of mass, I_P: moment of inertia about the pin). With a ramp,
// the same holds once the rotor runs at speed; here the rotor runs at speed from the start.

#include "mesh_io/rigid_body.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace
{

using namespace stalkdem;
using namespace stalkdem::mesh;

TriangleMesh oneTriangle(const Vec3& at)
{
    TriangleMesh m;
    m.vertices = {at, at + Vec3(0.01, 0, 0), at + Vec3(0, 0.01, 0)};
    m.faces = {{0, 1, 2}};
    return m;
}

struct Swing
{
    double period = 0;    ///< s, mean of the measured full periods
    double amplitude = 0; ///< rad, largest |relative angle| seen
};

Swing swing(double rpm, double theta0, double dt, double duration)
{
    const double R = 0.20, d = 0.05; // m: pin radius, pin to centre of mass
    BodySpec rotor{"rotor", oneTriangle(Vec3::Zero()), 0, 2e11, 0.3, {}};
    rotor.motion.kind = MotionKind::kRotation;
    rotor.motion.axis = Vec3::UnitZ();
    rotor.motion.omega = rpm * 2 * std::numbers::pi / 60;
    BodySpec hammer{"hammer", oneTriangle(Vec3(R, 0, 0)), 0, 2e11, 0.3, {}};
    hammer.motion.kind = MotionKind::kPivot;
    hammer.motion.axis_point = Vec3(R, 0, 0);
    hammer.motion.axis = Vec3::UnitZ();
    hammer.motion.mass = 1.2;
    hammer.motion.inertia = 1.2 * d * d + 4e-4;
    hammer.motion.center_of_mass = Vec3(R + d, 0, 0);
    hammer.motion.angle0 = theta0;
    hammer.motion.parent = 0;
    BodySystem sys({rotor, hammer}, Vec3::Zero());
    const std::vector<BodyLoad> none(2);
    sys.setLoads(none, 0.0);
    Swing s;
    double prev = theta0, last_crossing = -1;
    int crossings = 0;
    double first_crossing = 0;
    const auto steps = static_cast<long>(duration / dt);
    for (long k = 1; k <= steps; ++k)
    {
        sys.kick(0.5 * dt);
        sys.drift(dt);
        sys.updatePoses(k * dt);
        sys.setLoads(none, dt);
        sys.kick(0.5 * dt);
        const BodyReport r = sys.report(1);
        const double rel = r.angle - sys.report(0).angle; // hammer angle in the rotor frame
        s.amplitude = std::max(s.amplitude, std::abs(rel));
        if (prev > 0 && rel <= 0) // downward zero crossing, linearly interpolated
        {
            const double t = (k - 1) * dt + dt * prev / (prev - rel);
            if (crossings == 0)
                first_crossing = t;
            last_crossing = t;
            ++crossings;
        }
        prev = rel;
    }
    s.period = (last_crossing - first_crossing) / (crossings - 1);
    return s;
}

TEST(RotorHammer, LargeAmplitudePeriodInTheCentrifugalField)
{
    const double R = 0.20, d = 0.05, m = 1.2, I = 1.2 * d * d + 4e-4;
    for (double deg : {10.0, 60.0, 120.0})
    {
        const double rpm = 1600.0; // the paper's spindle speed (9RS-60 test, GB/T 20788)
        const double omega = rpm * 2 * std::numbers::pi / 60;
        const double theta0 = deg * std::numbers::pi / 180;
        const double exact = 4.0 * std::sqrt(I / (m * omega * omega * R * d)) *
                             std::comp_ellint_1(std::sin(theta0 / 2));
        const Swing s = swing(rpm, theta0, exact / 4000, 6.2 * exact);
        EXPECT_NEAR(s.period / exact - 1.0, 0.0, 1e-5) << deg << " deg";
        EXPECT_NEAR(s.amplitude / theta0 - 1.0, 0.0, 1e-3) << deg << " deg: no energy drift";
        std::printf("theta0 %5.1f deg: period %.6e s, exact %.6e s, error %+.2e; amplitude "
                    "error %+.2e\n",
                    deg, s.period, exact, s.period / exact - 1.0, s.amplitude / theta0 - 1.0);
    }
}

TEST(RotorHammer, RampedRotorAngleAndSpeed)
{
    BodySpec rotor{"rotor", oneTriangle(Vec3::Zero()), 0, 2e11, 0.3, {}};
    rotor.motion.kind = MotionKind::kRotation;
    rotor.motion.axis = Vec3(0, 0, 2); // normalised by BodySystem
    rotor.motion.axis_point = Vec3(0.1, 0, 0);
    rotor.motion.omega = 100.0;
    rotor.motion.ramp_time = 0.5;
    BodySystem sys({rotor}, Vec3::Zero());
    for (double t : {0.25, 0.5, 1.0})
    {
        sys.updatePoses(t);
        const BodyReport r = sys.report(0);
        const double angle = t < 0.5 ? 0.5 * 100.0 * t * t / 0.5 : 100.0 * (t - 0.25);
        EXPECT_NEAR(r.angle, angle, 1e-12 * angle);
        EXPECT_NEAR(r.angular_velocity, std::min(t / 0.5, 1.0) * 100.0, 1e-12);
        // a point of the mesh: rotated about the axis through (0.1, 0, 0)
        const Vec3 x = sys.pose(0).apply(Vec3(0.2, 0, 0));
        EXPECT_NEAR(x.x(), 0.1 + 0.1 * std::cos(angle), 1e-12);
        EXPECT_NEAR(x.y(), 0.1 * std::sin(angle), 1e-12);
        const Vec3 v = sys.velocityAt(0, x);
        EXPECT_NEAR(v.dot(x - Vec3(0.1, 0, 0)), 0.0, 1e-12);
        EXPECT_NEAR(v.norm(), 0.1 * r.angular_velocity, 1e-12);
    }
}

TEST(VelocitySchedule, DisplacementIsTheExactIntegral)
{
    VelocitySchedule s;
    s.time = {0.1, 0.3, 0.4};
    s.velocity = {Vec3(1, 0, 0), Vec3(3, -1, 0), Vec3(0, 0, 2)};
    // held at 1 before 0.1; linear to 3 at 0.3; linear to 0 at 0.4; held after
    EXPECT_NEAR(s.displacement(0.05).x(), 0.05, 1e-15);
    EXPECT_NEAR(s.displacement(0.2).x(), 0.1 + 0.1 * 1.5, 1e-15);
    EXPECT_NEAR(s.displacement(0.3).x(), 0.1 + 0.2 * 2.0, 1e-15);
    EXPECT_NEAR(s.displacement(0.5).x(), 0.5 + 0.1 * 1.5, 1e-15);
    EXPECT_NEAR(s.displacement(0.5).z(), 0.1 * 1.0 + 0.1 * 2.0, 1e-15);
    EXPECT_NEAR(s.at(0.35).y(), -0.5, 1e-15);
    EXPECT_NEAR(s.acceleration(0.2).x(), 10.0, 1e-12);
}

} // namespace
