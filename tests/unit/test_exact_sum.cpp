/// \file
/// ExactSum (src/core/exact_sum.hpp): its two-conversion add() against the direct 128-bit
/// conversion of x 2^70 (what it replaced), at every scale it accepts; sums independent of the
/// order and the split of their terms; and the refusal of terms it cannot hold.

#include "core/exact_sum.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace
{

using stalkdem::ExactSum;
using stalkdem::Int128;
using stalkdem::UInt128;

/// The reference: one 128-bit truncating conversion (a library call on x86-64).
UInt128 referenceBits(double x)
{
    return static_cast<UInt128>(static_cast<Int128>(std::ldexp(x, ExactSum::kFractionBits)));
}

TEST(ExactSum, AddEqualsThe128BitConversionAtEveryScale)
{
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> mantissa(1.0, 2.0);
    std::vector<double> xs = {0.0,
                              -0.0,
                              1.0,
                              -1.0,
                              0x1p-70,
                              0x1p-71,
                              -0x1p-69,
                              0x1p50,
                              0x1p55,
                              -0x1p55,
                              0x1p55 * 1.999,
                              std::nextafter(0x1p56, 0.0),
                              std::numeric_limits<double>::denorm_min(),
                              1e-300};
    for (int e = -80; e < 56; ++e)
        for (int k = 0; k < 200; ++k)
        {
            const double x = std::ldexp(mantissa(rng), e);
            xs.push_back(k % 2 ? x : -x);
        }
    for (const double x : xs)
    {
        ExactSum s;
        s.add(x);
        EXPECT_TRUE(s.bits() == referenceBits(x)) << "x = " << x;
    }
}

TEST(ExactSum, SameBitsInAnyOrderAndSplit)
{
    // Energy-like terms over twelve decades: a plain double sum depends on the order.
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-12.0, 0.0);
    std::vector<double> terms(20000);
    for (double& t : terms)
        t = std::pow(10.0, u(rng)) * (rng() % 3 == 0 ? -1.0 : 1.0);
    ExactSum forward;
    double plain_forward = 0;
    for (const double t : terms)
    {
        forward.add(t);
        plain_forward += t;
    }
    std::shuffle(terms.begin(), terms.end(), rng);
    ExactSum parts[3];
    double plain_shuffled = 0;
    for (std::size_t k = 0; k < terms.size(); ++k)
    {
        parts[k % 3].add(terms[k]);
        plain_shuffled += terms[k];
    }
    ExactSum joined;
    for (const ExactSum& p : parts)
        joined.add(p);
    EXPECT_TRUE(joined.bits() == forward.bits());
    EXPECT_NE(plain_forward, plain_shuffled) << "the terms do not exercise the order";
    EXPECT_NEAR(joined.value(), plain_forward, 1e-12 * std::abs(plain_forward));
}

TEST(ExactSum, RefusesTermsItCannotHold)
{
    ExactSum s;
    EXPECT_THROW(s.add(0x1p56), std::overflow_error);
    EXPECT_THROW(s.add(-0x1p57), std::overflow_error);
    EXPECT_THROW(s.add(std::numeric_limits<double>::quiet_NaN()), std::overflow_error);
    EXPECT_THROW(s.add(std::numeric_limits<double>::infinity()), std::overflow_error);
    EXPECT_TRUE(s.bits() == 0);
}

} // namespace
