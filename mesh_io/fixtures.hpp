#pragma once
/// \file
/// Parametric test fixtures of the paper (Zhang et al., corn-stalk DEM): the stalk impact
/// tester (pendulum hammer and sample clamp, Fig. 1), the three-point bending fixture (span
/// 60 mm), the compression plates and the 9RS-60 hammer crusher. Each generator returns
/// triangle meshes in metres; runs/geometry/fixtures.toml lists every dimension and
/// runs/geometry/README.md gives each one's source (paper or assumed), the frames and the
/// normal conventions. Closed solids have outward normals (counter-clockwise seen from
/// outside); the crusher's chamber, inlet and outlet are open shells whose normals point into
/// the space the particles occupy.
///
/// Also here: mass properties of a closed mesh (volume, centroid, inertia tensor) from the
/// divergence theorem, so that a deck can derive a hammer's mass, centre of mass and moment of
/// inertia from its density.

#include "mesh_io/triangle_mesh.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace stalkdem::mesh
{

// ---------------------------------------------------------------------------------------------
// Mass properties

/// Volume, centroid and inertia of a uniform solid bounded by a closed, consistently oriented
/// triangle mesh (several closed components may share a file as long as they do not overlap).
struct MassProperties
{
    double volume = 0;                                 ///< m^3, signed: < 0 if normals point in
    double mass = 0;                                   ///< kg, density * volume
    Vec3 centroid = Vec3::Zero();                      ///< m
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero(); ///< kg m^2 about the centroid

    /// Inertia tensor about `point` (parallel-axis theorem, Steiner).
    Eigen::Matrix3d inertiaAbout(const Vec3& point) const;
    /// Moment of inertia about the line through `point` along `axis` (any length > 0).
    double momentAbout(const Vec3& point, const Vec3& axis) const;
};

/// Mass properties of the solid bounded by `mesh` at uniform `density` (kg/m^3). Each face
/// with the reference point spans a signed tetrahedron; the solid's volume integrals of 1, x
/// and x x^T are the sums of the tetrahedra's (divergence theorem). Throws
/// std::invalid_argument when the enclosed volume is zero (no closed surface).
MassProperties massProperties(const TriangleMesh& mesh, double density = 1.0);

// ---------------------------------------------------------------------------------------------
// Generator results

/// One mesh to be written as <file>.stl.
struct FixturePart
{
    std::string file; ///< file name without folder, e.g. "bending_press.stl"
    TriangleMesh mesh;
    bool closed = true; ///< a closed solid with outward normals; false: an open shell
};

/// The parts of one fixture and lines of derived data (pivot, pin positions, mass properties)
/// that the CLI prints and runs/geometry/README.md records.
struct FixtureSet
{
    std::string name; ///< the deck table, e.g. "bending"
    std::vector<FixturePart> parts;
    std::vector<std::string> notes;
};

/// A parameter that is out of range: `key` is the geometry-deck key inside the fixture's table.
struct ParamProblem
{
    std::string key;
    std::string message;
};

// ---------------------------------------------------------------------------------------------
// 1. Stalk impact tester (paper Fig. 1: impact hammer, fixture, baseplate)
//
// Frame: z up; the stalk stands on the z axis; z = 0 is the clamp's top face. The hammer hangs
// straight down from its pivot axis (parallel to x) and swings in the y-z plane towards +y:
// its impact face is the head's +y face. A deck raises it to the release angle about the pivot.
// The paper gives none of these dimensions ("the same as in the test"): all are assumed.

struct ImpactTesterParams
{
    int segments = 48; ///< sides of the bore polygon
    // Hammer (assumed: a Charpy-like pendulum large enough to carry several times the paper's
    // largest fracture energy, 3.92 J in Table 2).
    Vec3 pivot{0.0, 0.0, 0.445};   ///< m, a point of the pivot axis (assumed)
    double arm_length = 0.380;     ///< m, pivot axis to the head's top face (assumed)
    double arm_overhang = 0.015;   ///< m, arm above the pivot axis (assumed)
    double arm_width = 0.025;      ///< m, along x (assumed)
    double arm_thickness = 0.012;  ///< m, along y (assumed)
    double head_width = 0.080;     ///< m, along x (assumed)
    double head_thickness = 0.040; ///< m, along y, the swing direction (assumed)
    double head_height = 0.050;    ///< m, along z (assumed)
    double density = 7850;         ///< kg/m^3, steel (assumed), for the printed mass properties
    // Clamp (assumed: a block with a bore that holds the stalk upright, on a baseplate).
    double clamp_width = 0.060;      ///< m, along x (assumed)
    double clamp_depth = 0.060;      ///< m, along y (assumed)
    double clamp_height = 0.040;     ///< m, along z (assumed)
    double bore_diameter = 0.024;    ///< m (assumed: takes the paper's 23.06 mm lower section)
    double bore_depth = 0.030;       ///< m (assumed)
    double base_width = 0.200;       ///< m, along x (assumed)
    double base_depth = 0.200;       ///< m, along y (assumed)
    double base_thickness = 0.015;   ///< m (assumed)
    double stalk_protrusion = 0.060; ///< m, stalk above the clamp's top face (assumed)
};

/// Where the hammer is, derived from the parameters.
struct ImpactHammerLayout
{
    Vec3 pivot;       ///< m, on the pivot axis
    Vec3 axis;        ///< unit, +x
    Vec3 face_centre; ///< m, centre of the impact face with the hammer hanging down
    Vec3 face_normal; ///< unit, +y (the swing direction at the bottom)
};

ImpactHammerLayout impactHammerLayout(const ImpactTesterParams& p);
std::vector<ParamProblem> problems(const ImpactTesterParams& p);
/// Parts impact_tester_hammer.stl (arm + head, one closed solid) and impact_tester_clamp.stl
/// (block with a blind bore, and the baseplate: two closed solids that touch).
FixtureSet impactTester(const ImpactTesterParams& p);

// ---------------------------------------------------------------------------------------------
// 2. Three-point bending fixture
//
// Frame: z up; the stalk lies along x on the two support rods, whose tops are at z = 0; the
// rods' axes are parallel to y at x = -span/2 and +span/2; the pressing rod is above the middle
// (x = 0) with its lowest line at z = press_bottom and moves down.

struct BendingParams
{
    int segments = 48;
    double span = 0.060;             ///< m, between the support axes (paper: span 60 mm)
    double support_diameter = 0.010; ///< m (assumed)
    double press_diameter = 0.010;   ///< m (assumed)
    double rod_length = 0.080;       ///< m, along y (assumed; the stalk is at most 21.2 mm wide)
    /// m, initial height of the pressing rod's lowest line above the supports' tops (assumed:
    /// 0.8 mm above the paper's largest bending sample, 21.20 mm).
    double press_bottom = 0.022;
};

std::vector<ParamProblem> problems(const BendingParams& p);
/// Parts bending_support_left.stl, bending_support_right.stl, bending_press.stl.
FixtureSet bending(const BendingParams& p);

// ---------------------------------------------------------------------------------------------
// 3. Compression plates
//
// Frame: z up; the lower plate's top face is z = 0, the upper plate's bottom face z = gap;
// both centred on the z axis, the stalk sample (40 mm long, paper) lies along x between them.

struct CompressionParams
{
    double plate_length = 0.100;    ///< m, along x (assumed; the sample is 40 mm long, paper)
    double plate_width = 0.100;     ///< m, along y (assumed)
    double plate_thickness = 0.010; ///< m (assumed)
    /// m, initial clearance between the plates (assumed: 1.94 mm above the paper's largest
    /// compression sample, 23.06 mm).
    double gap = 0.025;
};

std::vector<ParamProblem> problems(const CompressionParams& p);
/// Parts compression_lower.stl, compression_upper.stl.
FixtureSet compression(const CompressionParams& p);

// ---------------------------------------------------------------------------------------------
// 4. Hammer crusher (9RS-60 / 9RS-600 of the paper's validation; the paper gives no
// dimensions, only the spindle speed 1600 rpm: every size here is an assumption for a
// 9RS-60-class machine, listed in runs/geometry/README.md)
//
// Frame: the rotor axis is the y axis; z up; the chamber is the cylinder x^2 + z^2 < R^2,
// |y| < chamber_width/2. Angles in the x-z plane are measured from +x towards +z. The feed
// inlet is a vertical chute above the chamber over inlet_x_min < x < inlet_x_max, the outlet
// a vertical duct below it over outlet_x_min < x < outlet_x_max; both span the chamber width.

struct CrusherParams
{
    int chamber_segments = 64; ///< polygon sides of the chamber's full circle
    int rotor_segments = 48;
    int pin_segments = 16;
    int hole_segments = 16;
    double chamber_diameter = 0.600;    ///< m (assumed)
    double chamber_width = 0.300;       ///< m, along the axis (assumed)
    double inlet_x_min = -0.100;        ///< m (assumed)
    double inlet_x_max = 0.100;         ///< m (assumed)
    double inlet_top = 0.600;           ///< m, z of the chute's open top (assumed)
    double inlet_lid_z = 0.320;         ///< m, z of the plate closing the chute (assumed)
    double outlet_x_min = -0.100;       ///< m (assumed)
    double outlet_x_max = 0.100;        ///< m (assumed)
    double outlet_bottom = -0.500;      ///< m, z of the duct's open end (assumed)
    double shaft_diameter = 0.060;      ///< m (assumed)
    double disc_diameter = 0.400;       ///< m (assumed)
    double disc_thickness = 0.010;      ///< m (assumed)
    int disc_count = 5;                 ///< (assumed) the rotor has disc_count - 1 gaps for hammers
    double end_clearance = 0.005;       ///< m, outer disc face to chamber end wall (assumed)
    int pin_count = 4;                  ///< pins around the rotor (assumed)
    double pin_circle_diameter = 0.350; ///< m (assumed)
    double pin_diameter = 0.020;        ///< m (assumed)
    double pin_phase = 0.0;          ///< rad, angle of the first pin from +x towards +z (assumed)
    int hammers_per_gap = 1;         ///< hammers on each pin in each gap between discs (assumed)
    double hammer_length = 0.140;    ///< m, radial (assumed)
    double hammer_width = 0.050;     ///< m, tangential (assumed)
    double hammer_thickness = 0.008; ///< m, axial (assumed)
    double hole_diameter = 0.022;    ///< m, pin hole (assumed: 1 mm radial clearance on the pin)
    double hole_offset = 0.025;      ///< m, hole centre from the hammer's inner end (assumed)
    double density = 7850;           ///< kg/m^3, steel (assumed), for the printed mass properties
};

/// Where the pins and hammers are, derived from the parameters.
struct CrusherLayout
{
    double rotor_half_length = 0;    ///< m, the rotor spans |y| <= this
    std::vector<double> pin_angles;  ///< rad, from +x towards +z
    std::vector<double> hammer_y;    ///< m, mid-planes of the hammers (same on every pin)
    std::vector<double> gap_y_min;   ///< m, each gap between discs: from
    std::vector<double> gap_y_max;   ///< m, to
    double pin_radius_position = 0;  ///< m, pin axes' distance from the rotor axis
    double hammer_tip_radius = 0;    ///< m, of the tip edge's middle
    double hammer_corner_radius = 0; ///< m, of the tip corners (the swept circle)
};

CrusherLayout crusherLayout(const CrusherParams& p);
std::vector<ParamProblem> problems(const CrusherParams& p);
/// Parts crusher_rotor.stl (shaft and discs, one closed solid of revolution), crusher_pins.stl
/// (pin pieces spanning each gap), crusher_hammer.stl (one hammer in its own frame: pin-hole
/// axis on the y axis, the plate along +x from -hole_offset), crusher_hammers.stl (every
/// hammer at its place, hanging radially outward), crusher_chamber.stl, crusher_inlet.stl,
/// crusher_outlet.stl (open shells, normals into the chamber).
FixtureSet crusher(const CrusherParams& p);

/// The single hammer in its own frame (as written to crusher_hammer.stl).
TriangleMesh crusherHammer(const CrusherParams& p);

} // namespace stalkdem::mesh
