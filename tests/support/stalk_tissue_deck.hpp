#pragma once
/// \file
/// Deck text shared by the effects tests: three stalk tissues "lower", "upper" and "pith"
/// (E = 1e7 Pa, nu = 0.3, 500 kg/m^3), every pair with an interaction and one bond row of
/// normal stiffness `kn` (shear kn / 10), critical stresses `sigma` and a 1 mm disk.

#include <fmt/format.h>

#include <string>

namespace stalkdem::test
{

inline std::string stalkTissueTables(double kn = 1e10, double sigma = 1e6)
{
    const char* names[] = {"lower", "upper", "pith"};
    std::string s;
    for (const char* n : names)
        s += fmt::format("[[materials]]\nname = \"{}\"\nyoungs_modulus = 1e7\npoisson_ratio = "
                         "0.3\ndensity = 500\n\n",
                         n);
    for (int i = 0; i < 3; ++i)
        for (int j = i; j < 3; ++j)
            s += fmt::format("[[interactions]]\nmaterials = [\"{}\", \"{}\"]\nrestitution = 0.5\n"
                             "friction = 0.3\n\n[[bonds]]\nmaterials = [\"{}\", \"{}\"]\n"
                             "normal_stiffness = {:g}\nshear_stiffness = {:g}\n"
                             "critical_normal_stress = {:g}\ncritical_shear_stress = {:g}\n"
                             "disk_radius = 1e-3\n\n",
                             names[i], names[j], names[i], names[j], kn, 0.1 * kn, sigma, sigma);
    return s;
}

} // namespace stalkdem::test
