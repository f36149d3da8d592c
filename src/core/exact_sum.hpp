#pragma once
/// \file
/// Exact, order-independent sums of doubles in 128-bit fixed point. Each term is rounded once
/// to a multiple of 2^-kFractionBits (8.5e-22 in the summed unit) and the integers are added
/// modulo 2^128, which is associative and commutative: the total has the same bits whatever
/// the order of the terms and however they were split over ranks (the sum over ranks is an
/// integer sum too). Used for loads that feed back into the dynamics (body forces and torques
/// from many particles), so that a run gives the same answer on any number of ranks.

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace stalkdem
{

/// GCC/Clang's 128-bit integers (__extension__: not ISO C++, so -Wpedantic would object).
__extension__ typedef unsigned __int128 UInt128;
__extension__ typedef __int128 Int128;

class ExactSum
{
  public:
    /// Resolution 2^-70 ~ 8.5e-22 (N, N m, W): far below any force a contact produces.
    static constexpr int kFractionBits = 70;
    static constexpr double kScale = 0x1p70;
    /// Terms and totals must stay below 2^56 ~ 7.2e16 in magnitude (126 bits with the
    /// fraction), so that no sum of up to 2^70 terms can wrap.
    static constexpr double kLimit = 72057594037927936.0; // 2^56

    void add(double x)
    {
        if (!(std::abs(x) < kLimit)) // also catches NaN
            throw std::overflow_error("exact sum: term " + std::to_string(x) +
                                      " is not finite or above 2^56");
        // trunc(y) for y = x 2^70 (exact), toward zero: deterministic, and the same on every
        // rank. In two 64-bit conversions, not one 128-bit one (a library call): hi = trunc(y
        // 2^-63) and lo = trunc(y - hi 2^63), whose difference is exact and below 2^63, give
        // hi 2^63 + lo = trunc(y) (the same sign): the same bits in a few instructions
        // (test_exact_sum checks them against the 128-bit conversion).
        const double y = x * kScale;
        const auto hi = static_cast<std::int64_t>(y * 0x1p-63);
        const auto lo = static_cast<std::int64_t>(y - static_cast<double>(hi) * 0x1p63);
        _bits += (static_cast<UInt128>(static_cast<Int128>(hi)) << 63) +
                 static_cast<UInt128>(static_cast<Int128>(lo));
    }
    void add(const ExactSum& other) { _bits += other._bits; }
    double value() const
    {
        return std::ldexp(static_cast<double>(static_cast<Int128>(_bits)), -kFractionBits);
    }
    /// The raw integer, for reductions over ranks (add the words as one unsigned 128-bit
    /// integer, modulo 2^128).
    UInt128 bits() const { return _bits; }
    void setBits(UInt128 b) { _bits = b; }
    void reset() { _bits = 0; }

  private:
    UInt128 _bits = 0;
};

} // namespace stalkdem
