#pragma once
/// \file
/// Parallel bond with strength softening: a bond that reaches its critical stress does not
/// break at once but yields, dissipating up to its fracture energy G_f A. This is the
/// cohesive-crack idea of Hillerborg, Modeer & Petersson (1976, Cem. Concr. Res. 6, 773: a
/// crack keeps transmitting stress until the fracture energy per area is spent) applied to one
/// bond, as Itasca PFC's soft-bond model does (PFC documentation, "Soft-Bond Model"). Why the
/// stalk needs it: runs/paper/STALK_MODEL.md (a brittle bond stores sigma_c^2 A / (2 S_n), far
/// less than the impact test consumes once S_n is stiff enough for the bending test).
///
/// Until the strength envelope is reached it is exactly ParallelBond. Past it, the stored
/// force and moments are scaled back onto the current envelope
///   max(sigma_max / sigma_c, tau_max / tau_c) = s,    s = 1 - W / (G_f A),
/// where W is the elastic energy removed by those returns (the bond's dissipated work, kept
/// per bond). Pulled one way, dW = F du over the plastic opening u, so the force decays
/// exponentially, F = F_c exp(-F_c u / (G_f A)), and the work done tends to G_f A (an
/// exponential cohesive law). With [bonding] softening = "linear", s = sqrt(1 - W / (G_f A)):
/// then F = F_c (1 - u / u_f), W = F_c (u - u^2 / (2 u_f)), and the bond breaks at the opening
/// u_f = 2 G_f A / F_c, Hillerborg's linear softening. A softened bond still ends at the separation
/// limit (max_distance), or once a step would take W past G_f A. With G_f A below the elastic
/// energy at the peak the strength collapses within a few steps of the peak, as a brittle bond's
/// would; with fracture_energy = 0 the result is ParallelBond's bit for bit.

#include "physics/bond/parallel_bond.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string_view>

namespace stalkdem::physics
{

struct SofteningBond
{
    static constexpr std::string_view name = "softening_bond";

    static BondResult evaluate(const BondParams& p, const BondSwitches& sw, const BondInput& in,
                               const BondState& old)
    {
        BondResult r = ParallelBond::evaluate(p, sw, in, old);
        if (p.fracture_energy <= 0.0 || r.mode == BondBreakMode::kSeparation)
            return r;
        const double rb = p.disk_radius;
        const double area = std::numbers::pi * rb * rb;
        const double capacity = p.fracture_energy * area; // J
        const double left = std::max(0.0, 1.0 - old.dissipated / capacity);
        const double strength = sw.softening == SofteningLaw::kLinear ? std::sqrt(left) : left;
        const auto [s_ratio, t_ratio] = ParallelBond::stressRatios(p, sw, r.sigma_max, r.tau_max);
        const double ratio = std::max(s_ratio, t_ratio);
        r.mode = in.distance > p.max_distance ? BondBreakMode::kSeparation : BondBreakMode::kIntact;
        if (ratio <= strength || r.mode == BondBreakMode::kSeparation)
            return r;
        // Back onto the envelope: every stress is linear in the stored vectors, so one factor
        // brings the larger ratio to s; the elastic energy falls with its square.
        const double f = strength / ratio;
        const double released = r.elastic_energy * (1.0 - f * f);
        if (strength <= 0.0 || old.dissipated + released >= capacity)
        {
            // The simulation drops a broken bond and counts all its elastic energy as
            // dissipated, so nothing is counted here.
            r.mode = s_ratio >= t_ratio ? BondBreakMode::kTensile : BondBreakMode::kShear;
            r.state.dissipated = old.dissipated + r.elastic_energy;
            return r;
        }
        scale(r, f);
        r.state.dissipated = old.dissipated + released;
        r.dissipated_step = released;
        return r;
    }

    static void scale(BondResult& r, double f)
    {
        r.state.normal_force *= f;
        r.state.shear_force *= f;
        r.state.twist_moment *= f;
        r.state.bend_moment *= f;
        r.force_a *= f;
        r.torque_a *= f;
        r.torque_b *= f;
        r.sigma_max *= f;
        r.tau_max *= f;
        r.elastic_energy *= f * f;
    }
};

} // namespace stalkdem::physics
