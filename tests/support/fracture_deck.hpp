#pragma once
/// \file
/// The deck of the restart and rank-independence tests: the bundled fracture demo
/// (runs/demo/beam_impact.toml: a bonded beam struck by a prescribed impactor) plus a plane
/// floor, a free pendulum hammer and a paddle rotating at 3000 rpm, both from STL files written
/// into `dir`: bonded fracture, walls, a prescribed rotation and a contact-driven pendulum. The
/// hammer head hangs 200 mm below its pivot, 2 mm beside the beam, and swings into it at 5 m/s;
/// the paddle turns about z next to the beam's far half.

#include "support/stl_text.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace stalkdem::test
{

inline std::string fractureDeckText(const std::filesystem::path& dir)
{
    std::ifstream in(std::filesystem::path(STALKDEM_SOURCE_DIR) / "runs/demo/beam_impact.toml");
    std::stringstream text;
    text << in.rdbuf();
    writeAsciiStl(dir / "head.stl", box({0.020, -0.014, 0.0}, {0.040, -0.004, 0.012}));
    writeAsciiStl(dir / "paddle.stl", box({0.085, 0.0145, 0.0}, {0.095, 0.034, 0.012}));
    text << R"(
[[walls]]
name = "floor"
point = [0, 0, "-2.5 mm"]
normal = [0, 0, 1]
material = "steel"

[[bodies]]
name = "hammer"
material = "steel"
motion = "pivot"
axis_point = [0, "-9 mm", "206 mm"]
axis = [1, 0, 0]
mass = 2.0
moment_of_inertia = 0.08
center_of_mass = ["30 mm", "-9 mm", "6 mm"]
angular_velocity = 25.0
[[bodies.meshes]]
file = "head.stl"

[[bodies]]
name = "paddle"
material = "steel"
motion = "rotation"
axis_point = ["90 mm", "34 mm", 0]
axis = [0, 0, 1]
rpm = 3000
ramp_time = 1e-3
[[bodies.meshes]]
file = "paddle.stl"
)";
    return text.str();
}

} // namespace stalkdem::test
