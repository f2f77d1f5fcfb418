// The long-range attachments' projection: the nearest point of two balls, exactly.
#include <catch2/catch.hpp>
#include <random>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_state.hpp"
#include "systems/tether_system.hpp"
#include "test_support.hpp"

using namespace crease;

TEST_CASE("tethers: the projection finds the nearest point of the two balls", "[unit][tethers]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const auto random = [&] { return Vec3f(u(rng), u(rng), u(rng)); };
  int onCircle = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3f a0 = random(), a1 = random(), p = 2.0f * random();
    const float gap = (a1 - a0).norm();
    // Overlapping balls, from barely touching (the hung sheet's top edge) to nested.
    const float l0 = 0.2f + 0.8f * std::abs(u(rng)), l1 = std::max(gap - l0, 0.0f) + 0.01f + 0.5f * std::abs(u(rng));
    const Vec3f q = nearestInTwoBalls(p, a0, l0, a1, l1);
    CHECK((q - a0).norm() <= l0 * (1 + 1e-5f));
    CHECK((q - a1).norm() <= l1 * (1 + 1e-5f));
    if ((p - a0).norm() > l0 && (p - a1).norm() > l1 && std::abs((q - a0).norm() - l0) < 1e-5f &&
        std::abs((q - a1).norm() - l1) < 1e-5f)
      ++onCircle;
    // No feasible point of a fine random cloud around q is nearer to p.
    const float best = (q - p).norm();
    for (int k = 0; k < 2000; ++k) {
      const Vec3f c = q + 0.05f * random();
      if ((c - a0).norm() <= l0 && (c - a1).norm() <= l1) CHECK((c - p).norm() >= best - 1e-5f);
    }
  }
  CHECK(onCircle > 10);  // the circle case is exercised, not just the single-ball ones
}

TEST_CASE("tethers: a point between two barely overlapping balls lands where they meet", "[unit][tethers]") {
  // The middle of the top edge of a sheet hung from two corners 0.2 m apart, after gravity
  // moved it 3 mm down: it goes back to the midpoint, not part way as alternating would.
  const Vec3f q = nearestInTwoBalls({0.1f, -0.003f, 0}, {0, 0, 0}, 0.1f, {0.2f, 0, 0}, 0.1f);
  CHECK(q.x() == Approx(0.1f).margin(1e-6));
  CHECK(q.y() == Approx(0.0f).margin(1e-6));
  CHECK(q.z() == Approx(0.0f).margin(1e-6));
}

namespace {

// An L-shaped sheet: a 10 x 10 grid (1 cm cells) with the quadrant x > 5 cm, z > 5 cm cut
// away, pinned at its (x min, z max) corner.
struct LSheet {
  World world;
  SheetId id;
  std::vector<Vec3> rest;
};

void buildL(LSheet& l, bool cutQuadrant) {
  SheetDesc desc = test::gridSheet(test::squareGrid(0.1f, 11));
  test::cutSheet(desc, [&](float x, float z) { return !cutQuadrant || x < 0.05f || z < 0.05f; });
  const std::vector<Vec3>& used = desc.positions;
  l.rest = used;
  REQUIRE(l.world.addSheet(desc, &l.id).ok());
  uint32_t corner = 0;  // (0, 10) cm
  for (uint32_t i = 0; i < used.size(); ++i)
    if (used[i].x < 1e-6f && used[i].z > 0.1f - 1e-6f) corner = i;
  REQUIRE(l.world.pin(l.id, std::span<const uint32_t>(&corner, 1)).ok());
  REQUIRE(l.world.step(1e-3f).ok());  // bakes the tethers
}

}  // namespace

TEST_CASE("tethers: across a notch they follow the sheet, never the straight line", "[unit][tethers]") {
  // From the pin at (0, 10) cm the straight line to a point (x, z) of the lower-right arm
  // crosses the cut when x > 5 and x + z > 10 cm; the way along the sheet then turns at the
  // inner corner (5, 5): (10, 5) is 11.2 cm away in a straight line and 12.1 cm along it.
  for (bool cut : {false, true}) {
    LSheet l;
    buildL(l, cut);
    const TetherStore& ts = stateOf(l.world).tethers;
    REQUIRE(ts.pinTies == l.rest.size() - 1);
    const Vec3f pin = stateOf(l.world).particles.rest[ts.anchor[0][0]];
    for (size_t t = 0; t < ts.pinTies; ++t) {
      const Vec3f x = stateOf(l.world).particles.rest[ts.particle[t]];
      const float straight = (x - pin).norm();
      const Vec3f inner(0.05f, 0.0f, 0.05f);
      // Along the sheet: straight where the line stays on it, else around the inner corner.
      const bool blocked = cut && x.x() > 0.05f + 1e-6f && x.x() + x.z() > 0.1f + 1e-6f;
      const float along = blocked ? (inner - pin).norm() + (x - inner).norm() : straight;
      INFO("particle at (" << x.x() << ", " << x.z() << "), tether " << ts.length[t][0] << " m, along the sheet " << along);
      CHECK(ts.length[t][0] >= along * (1 - 1e-5f));  // never tighter than the sheet allows
      if (!cut)
        CHECK(ts.length[t][0] == straight);                // flat and convex: exact straight lines
      else
        // Any-angle paths on the flat sheet turn only at the inner corner: the geodesic. (Over
        // edges and hinges alone, a regular grid's directions (1,0), (0,1), (1,1), (1,-1),
        // (1,2), (2,1) would leave up to 1/cos(22.5 degrees) = 8.2%.)
        CHECK(ts.length[t][0] <= along * 1.0001f);
    }
  }
}

TEST_CASE("tethers: past the L's inner corner, particles are tied to the corner too", "[unit][tethers]") {
  // Every particle whose way to the pin turns at the inner corner (5, 5) cm, or runs straight
  // through it (x + z = 10 cm), is tied to the last particle that way turns at or passes
  // through: the inner corner, or one on the straight line on from it (where the line of sight
  // runs along an edge or through a vertex). Nothing else is tied, and the convex square has
  // no such ties.
  for (bool cut : {false, true}) {
    LSheet l;
    buildL(l, cut);
    const WorldState& w = stateOf(l.world);
    const TetherStore& ts = w.tethers;
    const Vec3f inner(0.05f, 0.0f, 0.05f);
    size_t blocked = 0;
    for (const Vec3& x : l.rest) blocked += cut && x.x > 0.05f + 1e-6f && x.x + x.z > 0.1f - 1e-6f;
    CHECK(ts.size() - ts.pinTies == blocked);
    REQUIRE(ts.groupStart.back() == ts.size());
    REQUIRE(ts.levelStart.back() == ts.groupStart.size() - 1);
    if (!cut) {
      CHECK(ts.groupStart.size() == 1);  // no groups, no levels
      continue;
    }
    std::vector<uint8_t> tiedBefore(w.particles.size(), 0);  // by an earlier level
    for (size_t k = 0; k + 1 < ts.levelStart.size(); ++k) {
      for (uint32_t g = ts.levelStart[k]; g < ts.levelStart[k + 1]; ++g) {
        const uint32_t corner = ts.anchor[ts.groupStart[g]][0];
        const Vec3f c = w.particles.rest[corner];
        // The first level's corner is the inner one; later ones were tied before.
        CHECK((k == 0 ? (c - inner).norm() < 1e-6f : tiedBefore[corner] == 1));
        float previous = 0;
        for (uint32_t t = ts.groupStart[g]; t < ts.groupStart[g + 1]; ++t) {
          const Vec3f x = w.particles.rest[ts.particle[t]];
          INFO("particle at (" << x.x() << ", " << x.z() << "), corner at (" << c.x() << ", " << c.z() << ")");
          CHECK(x.x() > 0.05f + 1e-6f);
          CHECK(x.x() + x.z() > 0.1f - 1e-6f);
          CHECK(ts.anchor[t] == std::array{corner, corner});
          CHECK(ts.length[t][0] == Approx((x - c).norm()).epsilon(1e-5));
          CHECK((c - inner).norm() + (x - c).norm() == Approx((x - inner).norm()).epsilon(1e-5));  // on the way
          CHECK(ts.length[t][0] >= previous);  // nearest first
          previous = ts.length[t][0];
        }
      }
      for (uint32_t t = ts.groupStart[ts.levelStart[k]]; t < ts.groupStart[ts.levelStart[k + 1]]; ++t)
        tiedBefore[ts.particle[t]] = 1;
    }
  }
}

TEST_CASE("tethers: a corner tie moves both ends by their masses and keeps their momentum", "[unit][tethers]") {
  // A corner of mass 1 and a particle of mass 3, 0.3 m apart, tied at 0.2 m: the 0.1 m is
  // shared 3 : 1, so their centre of mass stays put; slack, nothing moves.
  ParticleStore ps;
  ps.resize(2);
  ps.predicted[0] = {0, 0, 0, 1.0f};
  ps.predicted[1] = {0.3f, 0, 0, 1.0f / 3.0f};
  TetherStore ts;
  ts.particle = {1};
  ts.anchor = {{0, 0}};
  ts.length = {{0.2f, 0.2f}};
  ts.groupStart = {0, 1};
  ts.levelStart = {0, 1};
  const Vec3f centre = (ps.p(0) + 3 * ps.p(1)) / 4;
  REQUIRE(centre.x() == Approx(0.225f));
  solveCornerTies(ts, ps, 0, 1);
  CHECK((ps.p(1) - ps.p(0)).norm() == Approx(0.2f).epsilon(1e-6));
  CHECK(ps.p(0).x() == Approx(0.075f).epsilon(1e-5));
  CHECK(((ps.p(0) + 3 * ps.p(1)) / 4 - centre).norm() < 1e-6f);
  const Vec3f before[2] = {ps.p(0), ps.p(1)};
  solveCornerTies(ts, ps, 0, 1);  // now exactly at its length
  CHECK((ps.p(0) - before[0]).norm() < 1e-6f);
  CHECK((ps.p(1) - before[1]).norm() < 1e-6f);
}

TEST_CASE("tethers: across a slit they go round its tip, and a tilted L builds", "[unit][tethers]") {
  // 2 x 2 cells of 10 cm with a slit along z = 10 cm from the edge x = 20 cm to the centre
  // (vertex 4, the tip); vertex 9 is a second vertex at (20, 10) cm, below the slit. Pinned at
  // (20, 20) cm. Both sides of the slit in one place once made the line of sight walk at
  // random (a tether cut across the slit) or the search loop forever.
  {
    World world;
    SheetDesc desc;
    SheetId id;
    const float at[10][2] = {{.2f, 0}, {.1f, 0}, {0, 0}, {.2f, .1f}, {.1f, .1f}, {0, .1f}, {.2f, .2f}, {.1f, .2f}, {0, .2f}, {.2f, .1f}};
    for (const auto& p : at) desc.positions.push_back(Vec3{p[0], 0, p[1]});
    desc.triangles = {{4, 5, 8}, {1, 2, 5}, {0, 4, 9}, {1, 5, 4}, {4, 8, 7}, {3, 4, 7}, {0, 1, 4}, {3, 7, 6}};
    REQUIRE(world.addSheet(desc, &id).ok());
    const uint32_t pin = 6;
    REQUIRE(world.pin(id, std::span<const uint32_t>(&pin, 1)).ok());
    REQUIRE(world.step(1e-3f).ok());
    const WorldState& w = stateOf(world);
    const Vec3f tip = w.particles.rest[w.sheets[0].particleBegin + w.sheets[0].slot(4)];
    const Vec3f pinned = w.particles.rest[w.sheets[0].particleBegin + w.sheets[0].slot(6)];
    for (size_t t = 0; t < w.tethers.pinTies; ++t) {
      const Vec3f x = w.particles.rest[w.tethers.particle[t]];
      // Below the slit (z < 10 cm, or on its lower side) the way runs round the tip.
      const bool below = x.z() < 0.1f - 1e-6f || w.tethers.particle[t] == w.sheets[0].particleBegin + w.sheets[0].slot(9);
      const float along = below ? (pinned - tip).norm() + (x - tip).norm() : (x - pinned).norm();
      INFO("particle at (" << x.x() << ", " << x.z() << "): tether " << w.tethers.length[t][0] << " m, along " << along);
      CHECK(w.tethers.length[t][0] >= along * (1 - 1e-5f));
    }
  }
  // An L of five 10 cm cells in a tilted plane: a hinge shortcut grazing the inner corner is a
  // link the line of sight refuses, which once sent the search round in a loop.
  World world;
  SheetDesc desc;
  SheetId id;
  desc.positions = {{0, 0, 0},
                    {0.0877920166f, 0.0417383723f, 0.0234621037f},
                    {0.0199330822f, -0.0764129013f, 0.0613493398f},
                    {0.107725099f, -0.0346745253f, 0.0848114416f},
                    {0.175584033f, 0.0834767446f, 0.0469242074f},
                    {0.195517108f, 0.00706384657f, 0.108273551f},
                    {0.263376057f, 0.125215128f, 0.0703863129f},
                    {0.283309132f, 0.0488022231f, 0.131735653f},
                    {0.0398661643f, -0.152825803f, 0.12269868f},
                    {0.127658173f, -0.111087427f, 0.146160781f},
                    {0.215450197f, -0.0693490505f, 0.169622883f}};
  desc.triangles = {{0, 1, 2}, {1, 3, 2}, {1, 4, 3}, {4, 5, 3}, {4, 6, 7}, {4, 7, 5}, {2, 3, 8}, {3, 9, 8}, {3, 5, 10}, {3, 10, 9}};
  REQUIRE(world.addSheet(desc, &id).ok());
  const uint32_t pin = 2;
  REQUIRE(world.pin(id, std::span<const uint32_t>(&pin, 1)).ok());
  REQUIRE(world.step(1e-3f).ok());
  CHECK(stateOf(world).tethers.pinTies == 10);
}
