// A game's loop around Crease: a fixed 60 Hz physics step behind frames of uneven length (an
// accumulator), a corner grabbed where the player clicks, lifted and let go, a ball the game
// rolls through the lifted flap (a sphere collider it steers every frame), and the vertex
// buffer read every frame. The world runs on the calling thread: no oneTBB for the host to link.
// Exits 0 if the sheet ends finite, outside the ball and the floor, with the grab held.
#include <crease/crease.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

// Every call returns a [[nodiscard]] Status; its message names the field or element at fault.
void must(const crease::Status& s) {
  if (!s.ok()) std::fprintf(stderr, "game_loop: %s\n", s.message.c_str()), std::exit(1);
}

}  // namespace

int main() {
  crease::World world;
  // A 30 cm sheet lying on the floor (a plane), its vertices the paper's half-thickness up.
  crease::GridDesc grid;
  grid.sizeX = grid.sizeZ = 0.3f;
  grid.resolutionX = grid.resolutionZ = 24;
  grid.origin = {-0.15f, 5e-5f, -0.15f};
  crease::GridMesh mesh;
  must(crease::makeGrid(grid, &mesh));
  crease::SheetDesc sheet;
  sheet.positions = mesh.positions;
  sheet.triangles = mesh.triangles;
  sheet.systems = crease::kSystemStretch | crease::kSystemBend | crease::kSystemBoxCollision;
  crease::SheetId paper;
  must(world.addSheet(sheet, &paper));
  crease::ColliderDesc floor;
  floor.shape = crease::ColliderShape::kPlane;
  floor.normal = {0, 1, 0};
  must(world.addCollider(floor, nullptr));
  crease::ColliderDesc ball;  // rolls along x at 0.5 m/s, 5 mm above the floor
  ball.shape = crease::ColliderShape::kSphere;
  ball.center = {-0.4f, 0.045f, 0.1f};
  ball.radius = 0.04f;
  crease::ColliderId ballId;
  must(world.addCollider(ball, &ballId));
  must(world.bake());  // set-up at load time

  const size_t n = world.particleCount(paper), stride = 6;
  std::vector<float> vertices(n * stride);  // position, normal
  const float kStep = 1.0f / 60.0f;
  double accumulator = 0, gameTime = 0;
  crease::HandleId grab;
  uint32_t grabbed = 0;
  float grabbedY = 0, liftedY = 0;
  size_t pushed = 0;  // the most particles the ball pushed in one step
  for (int frame = 0; frame < 300; ++frame) {
    const double frameTime = frame % 3 == 0 ? 1.0 / 30.0 : 1.0 / 90.0;  // uneven frames
    gameTime += frameTime;
    // The game moves the ball to where it should be at the end of this frame.
    const float rolled = float(std::clamp(gameTime - 2.0, 0.0, 1.6) * 0.5);
    must(world.setColliderTarget(ballId, {rolled, 0, 0}, float(frameTime)));
    if (frame == 30) {  // the player clicks near the sheet's far corner: grab the nearest vertex
      const float click[3] = {0.16f, 0.0f, 0.16f};
      float best = INFINITY;
      for (uint32_t i = 0; i < n; ++i) {
        const float* p = &vertices[i * stride];
        const float d = std::hypot(p[0] - click[0], p[1] - click[1], p[2] - click[2]);
        if (d < best) best = d, grabbed = i;
      }
      crease::HandleDesc h;
      h.sheet = paper, h.particles = {grabbed};  // held where it lies
      must(world.addHandle(h, &grab));
      grabbedY = vertices[grabbed * stride + 1];
    }
    if (frame >= 30 && frame < 120)  // dragged up 10 cm over 90 frames, then held
      must(world.setHandleTarget(grab, {0, 0.1f * float(frame + 1 - 30) / 90.0f, 0}, float(frameTime)));
    if (frame == 270) {
      liftedY = vertices[grabbed * stride + 1];
      must(world.removeHandle(grab));  // let go
    }
    for (accumulator += frameTime; accumulator >= kStep; accumulator -= kStep) {
      must(world.step(kStep));
      crease::ColliderContact touch;  // what the ball did: a game plays a sound, slows the ball
      must(world.colliderContact(ballId, &touch));
      pushed = std::max(pushed, touch.particles);
    }
    must(world.copyVertices(paper, vertices, stride, 0, 3));
  }
  const crease::SheetMeasures m = world.measure(paper);
  std::printf("game_loop: %.2f s of game time, %.3f s simulated; the ball pushed up to %zu particles; the corner "
              "rose %.1f mm while held; deepest inside the ball or floor %.3g mm\n",
              gameTime, world.time(), pushed, 1e3 * (liftedY - grabbedY), 1e3 * m.penetration);
  const bool lifted = std::abs(liftedY - grabbedY - 0.1f) < 0.01f;
  return m.finite && m.penetration <= 0.5e-4 && lifted && pushed > 0 ? 0 : 2;
}
