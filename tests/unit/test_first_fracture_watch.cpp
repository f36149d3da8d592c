/// driver::FirstFractureWatch against the cases of postproc's FirstFracturePeak tests
/// (tests/python/test_paper_scripts.py), which fix observables.first_fracture_samples: the
/// watch must find the same row on the same rows, or a run stopped by it would hold another
/// first fracture than the reading of its whole run.

#include "driver/first_fracture_watch.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace
{

using stalkdem::FirstFractureWatch;

/// The row (index) where the watch sees the fracture, if it does; row i has time i.
std::optional<int> fractureRow(const std::vector<double>& load,
                               const std::vector<std::uint64_t>& broken, double arm = 10.0)
{
    FirstFractureWatch w(0.1, arm);
    for (std::size_t i = 0; i < load.size(); ++i)
    {
        w.row(double(i), load[i], broken[i]);
        if (w.seen())
            return int(w.time());
    }
    return std::nullopt;
}

TEST(FirstFractureWatch, OnlyADropWithBondsBrokenSinceTheMaximumCounts)
{
    const std::vector<double> load = {0, 40, 30, 100, 80, 150, 20};
    // The 40 -> 30 N and 100 -> 80 N drops break no bond (contact settling, ringing).
    EXPECT_EQ(fractureRow(load, {0, 0, 0, 0, 0, 0, 7}), 6);
    // Bonds broken before the running maximum do not make a later dip a fracture: the dip
    // at row 4 follows bonds broken after row 3's maximum.
    EXPECT_EQ(fractureRow(load, {0, 2, 2, 2, 3, 3, 9}), 4);
    FirstFractureWatch w(0.1, 10.0);
    const std::vector<std::uint64_t> broken = {0, 2, 2, 2, 3};
    for (std::size_t i = 0; i < broken.size(); ++i)
        w.row(double(i), load[i], broken[i]);
    EXPECT_EQ(w.peak(), 100.0); // the load at the first fracture
}

TEST(FirstFractureWatch, SmallDipsAndUnarmedDropsDoNotCount)
{
    // 95 is only 5 % below 100; the drop from 8 to 1 N comes before the 10 N arming load.
    EXPECT_EQ(fractureRow({0, 8, 1, 100, 95, 120, 60}, {0, 1, 2, 3, 4, 5, 6}), 6);
    EXPECT_EQ(fractureRow({0, 10, 20, 30, 40}, {0, 1, 2, 3, 4}), std::nullopt);
    // A drop of exactly 10 % is not below 90 % of the maximum.
    EXPECT_EQ(fractureRow({0, 100, 90}, {0, 0, 1}), std::nullopt);
}

TEST(FirstFractureWatch, TheFirstFractureStays)
{
    FirstFractureWatch w(0.1, 10.0);
    w.row(0.0, 100, 0);
    w.row(1.0, 50, 3);
    w.row(2.0, 300, 3); // re-loading after the fracture
    w.row(3.0, 10, 9);
    EXPECT_TRUE(w.seen());
    EXPECT_EQ(w.time(), 1.0);
    EXPECT_EQ(w.peak(), 100.0);
}

} // namespace
