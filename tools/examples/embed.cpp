// A minimal host loop: create a world, add a sheet and a box, step at 60 Hz on the host's
// own oneTBB arena, and copy positions and normals into a vertex buffer every frame.
// Built against the installed package by the tests (tests/consumer) and with the tools.
#include <crease/crease.hpp>
#include <crease/tbb_arena.hpp>

#include <cstdio>
#include <vector>

int main() {
  tbb::task_arena arena(2);  // the host's threads; the world runs its sweeps in them
  crease::World world;
  if (crease::Status s = crease::setTaskArena(world, arena); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;

  // A 20 cm sheet of 80 g/m^2 paper, 32 x 32 particles, 10 cm above a table.
  crease::GridDesc grid;
  grid.sizeX = grid.sizeZ = 0.2f;
  grid.resolutionX = grid.resolutionZ = 32;
  grid.origin = {-0.1f, 0.1f, -0.1f};
  crease::GridMesh mesh;
  crease::SheetDesc sheet;
  if (crease::Status s = crease::makeGrid(grid, &mesh); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;
  sheet.positions = mesh.positions;
  sheet.triangles = mesh.triangles;
  sheet.systems = crease::kSystemStretch | crease::kSystemBend | crease::kSystemBoxCollision;
  crease::SheetId paper;
  crease::BoxId table;
  crease::BoxDesc box;
  box.min = {-0.3f, -0.02f, -0.3f};
  box.max = {0.3f, 0.0f, 0.3f};
  crease::SolverSettings solver;
  solver.substeps = 2;
  solver.iterations = 10;
  if (crease::Status s = world.addSheet(sheet, &paper); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;
  if (crease::Status s = world.addBox(box, &table); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;
  if (crease::Status s = world.setSolver(solver); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;
  if (crease::Status s = world.bake(); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;  // at load time

  // The host's vertex buffer: position (3 floats), normal (3 floats), uv (2 floats).
  const size_t stride = 8;
  std::vector<float> vertices(world.particleCount(paper) * stride);
  for (int frame = 0; frame < 60; ++frame) {  // one second at 60 Hz
    if (crease::Status s = world.step(1.0f / 60.0f); !s.ok()) return std::fprintf(stderr, "%s\n", s.message.c_str()), 3;
    if (crease::Status s = world.copyVertices(paper, vertices, stride, 0, 3); !s.ok())
      return std::fprintf(stderr, "%s\n", s.message.c_str()), 1;
  }
  const crease::SheetMeasures m = world.measure(paper);
  std::printf("embed: 60 frames, %zu particles, lowest point %.4f m, max edge strain %.2g, state hash %016llx\n",
              world.particleCount(paper), [&] {
                float lowest = vertices[1];
                for (size_t k = 0; k < vertices.size(); k += stride) lowest = std::min(lowest, vertices[k + 1]);
                return double(lowest);
              }(), m.maxEdgeStrain, static_cast<unsigned long long>(world.stateHash()));
  return m.finite ? 0 : 3;
}
