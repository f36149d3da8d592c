#pragma once
/// \file
/// Bonded corn-stalk geometry: equal spheres packed in elliptical rings that follow the
/// stalk's cross-section, layer by layer along its axis. The outer ring (and any further ring
/// inside the skin thickness) is outer skin, lower or upper by internode; the rest is pulp.
/// The packing is described in runs/paper/STALK_MODEL.md. Pure geometry: no deck, no I/O.

#include "core/types.hpp"

#include <cstdint>
#include <limits>
#include <vector>

namespace stalkdem
{

/// How a section is filled inside its skin ring (runs/paper/STALK_MODEL.md, "Packing").
enum class StalkPacking
{
    /// Rings shrunk by one spacing each, then a line along the long axis: the core jumps
    /// between a ring, a line and a centre particle as the section grows.
    kRings,
    /// The skin rings as above, and inside them a triangular lattice of the spacing, clipped
    /// where it would touch a ring; successive layers take the lattice's three offsets of a
    /// close packing in turn, so the pulp count follows the section's area.
    kHexCore,
};

struct StalkSpec
{
    double particle_radius = 2e-3;         ///< m (paper: 2 mm spheres)
    double spacing = 4e-3;                 ///< m, centre distance in a ring and between layers
    std::vector<double> internode_lengths; ///< m, internode 1 (root side) first
    std::vector<double> long_diameter;     ///< m, at each internode's mid-length
    std::vector<double> short_diameter;    ///< m, at each internode's mid-length
    /// m; one value for the whole stalk or one per internode (the rind thins toward the
    /// tip). The outer ring is always skin; a ring further in is skin while it lies within it.
    std::vector<double> skin_thickness{0.0};
    int first_upper_internode = 6;                ///< paper: the ear at node 5 splits lower/upper
    int lower_skin = 0, upper_skin = 0, pulp = 0; ///< material indices
    double cut_from = 0;                          ///< m from the root end
    double cut_to = std::numeric_limits<double>::infinity(); ///< m from the root end
    double scale_long = 1, scale_short = 1; ///< applied to the interpolated diameters
    /// kg/m^3 of the real rind and pith. When both are > 0, the skin particles of an internode
    /// share the mass of its real rind (thickness skin_thickness) and its pulp particles the
    /// mass of its pith (at mid-length, per layer spacing), so the model weighs what the stalk
    /// weighs although its skin ring is one particle (4 mm) thick; otherwise particles take
    /// their material's density.
    double rind_density = 0, pith_density = 0;
    StalkPacking packing = StalkPacking::kRings;
};

struct StalkParticle
{
    Vec3 local;        ///< m: x along the long axis, y along the short axis, z from cut_from
    int material = 0;  ///< index from StalkSpec
    int internode = 0; ///< 1-based
    int ring = 0;      ///< 0 = outermost; -1 = the line of particles at the core (0 when the
                       ///< section is too thin for a ring and the line is all there is);
                       ///< kHexCore: the lattice inside the rings is the ring after the last
    int layer = 0;     ///< 0-based from cut_from
    double mass = 0;   ///< kg; 0: from the material's density
};

struct StalkLayer
{
    double s = 0;      ///< m from the root end
    int internode = 0; ///< 1-based
    int skin = 0, pulp = 0;
    double long_diameter = 0, short_diameter = 0; ///< m, the section this layer was cut to
};

struct StalkBuild
{
    std::vector<StalkParticle> particles; ///< layer by layer, rings outside in
    std::vector<StalkLayer> layers;
};

/// Throws std::invalid_argument naming the field for inconsistent or unphysical input.
StalkBuild buildStalk(const StalkSpec& spec);

/// Section diameters (long, short) at `s` m from the root end: linear between internode
/// mid-lengths, constant beyond the first and last.
std::pair<double, double> stalkDiameters(const StalkSpec& spec, double s);

/// 1-based internode that contains `s` (the last one for s at or past the tip).
int stalkInternode(const StalkSpec& spec, double s);

/// Skin thickness (m) of the 1-based `internode`.
double stalkSkinThickness(const StalkSpec& spec, int internode);

} // namespace stalkdem
