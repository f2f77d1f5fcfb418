#pragma once
// Diagnostics behind the metrics of DESIGN 3.2. They read the stores and never run
// inside World::step, so they cost the simulation nothing.
#include <array>
#include <cstdint>

#include "crease/world.hpp"
#include "ecs/particle_store.hpp"

namespace crease {

class WorldState;
struct SheetRecord;

SheetMeasures measureSheet(const WorldState& w, const SheetRecord& sheet);
// Angle (degrees) between the area-weighted mean normals of the triangles whose rest
// centroids lie left and right of the line (x0, z0)-(x1, z1); NaN if a side is empty.
double probeFoldAngleDeg(const ParticleStore& ps, const SheetRecord& sheet, std::array<float, 4> lineXZ);
// The RMS distance (m) of the yielded hinges' rest midpoints from the infinite line through
// (x0, z0) and (x1, z1), each weighted by |k_p| times its rest hinge length; NaN without one.
double probeCreaseOffset(const WorldState& w, uint32_t sheet, std::array<float, 4> lineXZ);
// FNV-1a (64 bit) over the bits of every position.
uint64_t hashPositions(const ParticleStore& ps);

}  // namespace crease
