// Step throughput (issue 2): one World::step of a flat-then-falling sheet pinned at two
// corners, 5 iterations, at several sizes. Reports ns per constraint projection.
#include <benchmark/benchmark.h>

#include "crease/grid.hpp"
#include "crease/world.hpp"

using namespace crease;

namespace {

void BM_Step(benchmark::State& state) {
  const int n = int(state.range(0));
  const int threads = int(state.range(1));
  GridDesc g;
  g.sizeX = g.sizeZ = 0.01f * float(n - 1);  // 1 cm cells
  g.resolutionX = g.resolutionZ = n;
  g.origin = {0, 1, 0};
  GridMesh mesh;
  makeGrid(g, &mesh);
  SheetDesc s;
  s.positions = mesh.positions;
  s.triangles = mesh.triangles;
  World world;
  world.setThreads(threads);
  SolverSettings solver;
  solver.iterations = 5;
  world.setSolver(solver);
  SheetId id;
  if (!world.addSheet(s, &id).ok()) return state.SkipWithError("sheet refused");
  const uint32_t corners[2] = {uint32_t((n - 1) * n), uint32_t(n * n - 1)};
  world.pin(id, corners);
  world.step(1.0f / 60.0f);  // bake outside the timing
  for (auto _ : state) world.step(1.0f / 60.0f);
  const WorldInfo info = world.info();
  const double projections = double(solver.iterations) * double(info.edges + info.stencils);
  state.counters["particles"] = double(info.particles);
  state.counters["ns_per_projection"] =
      benchmark::Counter(projections, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["colours_stretch"] = info.stretchColours;
  state.counters["colours_bend"] = info.bendColours;
}

}  // namespace

BENCHMARK(BM_Step)
    ->ArgNames({"n", "threads"})
    ->Args({11, 1})
    ->Args({64, 1})
    ->Args({128, 1})
    ->Args({256, 1})
    ->Args({256, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
