// Step throughput: one World::step of a flat sheet falling freely (1 cm cells, 5
// iterations, 1 substep), swept over sheet size, thread count and solver variant.
// Reports ns per constraint projection = time / (iterations x (edges + stencils)).
//
//   build/bin/crease_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "crease/grid.hpp"
#include "crease/world.hpp"
#include "engine/src/world_internal.hpp"

using namespace crease;

namespace {

// colored-gs as shipped (AVX2, banded layout on large sheets); the scalar kernels; mesh-order
// Gauss-Seidel; and colored-gs with the flat layout (every colour one range over the sheet).
enum Variant { kColoredSimd, kColoredScalar, kSerial, kColoredFlat };
const char* kVariantNames[] = {"colored-gs", "colored-gs-scalar", "serial-gs", "colored-gs-flat"};

// Set-up a benchmark cannot do without: a refusal ends the run with its message.
void must(const Status& s) {
  if (s.ok()) return;
  std::fprintf(stderr, "crease_bench: %s\n", s.message.c_str());
  std::abort();
}

// An n x n sheet of 1 cm cells, 1 m up.
SheetDesc flatSheet(int n) {
  GridDesc g;
  g.sizeX = g.sizeZ = 0.01f * float(n - 1);
  g.resolutionX = g.resolutionZ = n;
  g.origin = {0, 1, 0};
  GridMesh mesh;
  must(makeGrid(g, &mesh));
  SheetDesc s;
  s.positions = std::move(mesh.positions);
  s.triangles = std::move(mesh.triangles);
  return s;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void BM_Step(benchmark::State& state) {
  const int n = int(state.range(0));
  const int threads = int(state.range(1));
  const Variant variant = Variant(state.range(2));
  SheetDesc s = flatSheet(n);
  World world;
  must(world.setThreads(threads));
  SolverSettings solver;
  solver.iterations = 5;
  solver.method = variant == kSerial ? SolverMethod::kSerialGaussSeidel : SolverMethod::kColoredGaussSeidel;
  solver.vectorize = variant != kColoredScalar;
  stateOf(world).banding = variant != kColoredFlat;
  must(world.setSolver(solver));
  SheetId id;
  if (!world.addSheet(s, &id).ok()) return state.SkipWithError("sheet refused");
  s = {};  // the world keeps what it needs: peak RSS then measures the engine, not this host
  must(world.step(1.0f / 60.0f));  // bake outside the timing
  for (auto _ : state) must(world.step(1.0f / 60.0f));
  const WorldInfo info = world.info();
  const double projections = double(solver.iterations) * double(info.edges + info.stencils);
  state.SetLabel(kVariantNames[variant]);
  state.counters["particles"] = double(info.particles);
  state.counters["ns_per_projection"] =
      benchmark::Counter(projections, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["colours_stretch"] = info.stretchColours;
  state.counters["colours_bend"] = info.bendColours;
}

// Two threads against one, measured in one process: a 1-thread and a 2-thread world of the
// same sheet (colored-gs as shipped) take turns, a few steps each, so both meet the same noise
// from the machine's other tenants; the speed-up is the ratio of the medians. Each turn's first
// step is not timed: it finds its sheet evicted from the cache by the other world's, and
// stepping the two strictly in turn (every step cold) read 1.85-1.98x where a world stepping
// on its own is warm. Separate benchmark runs of the two (BM_Step) meet different noise on a
// shared machine: their ratio has read 1.34x to 1.90x at 256 x 256 on one day.
void BM_ThreadSpeedup(benchmark::State& state) {
  const int n = int(state.range(0));
  SheetDesc s = flatSheet(n);
  SolverSettings solver;
  solver.iterations = 5;
  World worlds[2];
  for (int k = 0; k < 2; ++k) {
    must(worlds[k].setThreads(k + 1));
    must(worlds[k].setSolver(solver));
    SheetId id;
    if (!worlds[k].addSheet(s, &id).ok()) return state.SkipWithError("sheet refused");
    must(worlds[k].step(1.0f / 60.0f));  // bake outside the timing
  }
  constexpr int kTimedSteps = 4;  // a turn: one step to warm up, then these
  std::vector<double> ms[2];
  int first = 0;  // which goes first alternates
  for (auto _ : state) {
    for (int j = 0; j < 2; ++j) {
      World& world = worlds[(first + j) % 2];
      must(world.step(1.0f / 60.0f));
      for (int t = 0; t < kTimedSteps; ++t) {
        const auto start = std::chrono::steady_clock::now();
        must(world.step(1.0f / 60.0f));
        ms[(first + j) % 2].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      }
    }
    first = 1 - first;
  }
  const double one = median(ms[0]), two = median(ms[1]);
  state.counters["ms_1_thread"] = one;
  state.counters["ms_2_threads"] = two;
  state.counters["speedup"] = one / two;
}

// The step after a change a game makes at any time, against a steady step, in one process:
// an n x n sheet (1 cm cells) hung by two corners at the default solver. Each iteration times
// a steady step, makes the change, times the step after it and the one after that (steady
// again, in what now runs), and undoes the change (untimed, with a step of its own). Reports
// the medians and their ratios (issue 33: at most 3x).
enum Change { kPin, kUnpin, kAddHandle, kRemoveHandle, kToPbd, kToSerial };
const char* kChangeNames[] = {"pin", "unpin", "add-handle", "remove-handle", "method-pbd", "method-serial-gs"};

void BM_Hitch(benchmark::State& state) {
  const int n = int(state.range(0));
  const Change change = Change(state.range(1));
  World world;
  SheetId id;
  if (!world.addSheet(flatSheet(n), &id).ok()) return state.SkipWithError("sheet refused");
  const uint32_t corners[] = {0, uint32_t(n - 1)}, middle[] = {uint32_t(n * (n / 2) + n / 2)};
  must(world.pin(id, corners));
  if (change == kUnpin) must(world.pin(id, middle));
  for (int k = 0; k < 30; ++k) must(world.step(1.0f / 60.0f));
  HandleId handle;
  const auto timedStep = [&] {
    const auto start = std::chrono::steady_clock::now();
    must(world.step(1.0f / 60.0f));
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };
  HandleDesc grab;
  grab.sheet = id;
  grab.particles = {middle[0]};
  if (change == kRemoveHandle) must(world.addHandle(grab, &handle));
  SolverSettings other;
  other.method = change == kToSerial ? SolverMethod::kSerialGaussSeidel : SolverMethod::kPbd;
  std::vector<double> steady, after, settled;  // settled: the step after that
  for (auto _ : state) {
    steady.push_back(timedStep());
    switch (change) {  // the change, timed in the step after it, then undone
      case kPin: must(world.pin(id, middle)); break;
      case kUnpin: must(world.unpin(id, middle)); break;
      case kAddHandle: must(world.addHandle(grab, &handle)); break;
      case kRemoveHandle: must(world.removeHandle(handle)); break;
      case kToPbd:
      case kToSerial: must(world.setSolver(other)); break;
    }
    after.push_back(timedStep());
    settled.push_back(timedStep());
    switch (change) {
      case kPin: must(world.unpin(id, middle)); break;
      case kUnpin: must(world.pin(id, middle)); break;
      case kAddHandle: must(world.removeHandle(handle)); break;
      case kRemoveHandle: must(world.addHandle(grab, &handle)); break;
      case kToPbd:
      case kToSerial: must(world.setSolver({})); break;
    }
    must(world.step(1.0f / 60.0f));
  }
  const double a = median(steady), b = median(after), c = median(settled);
  state.SetLabel(kChangeNames[change]);
  state.counters["ms_steady"] = a;
  state.counters["ms_after"] = b;
  state.counters["ms_settled"] = c;
  state.counters["ratio"] = b / a;
  state.counters["ratio_settled"] = b / c;  // against a steady step of what now runs
}

// A sheet asleep against the same sheet awake, in one process: n x n (1 cm cells) lying on a
// box at the default solver, one world with SheetDesc::sleep and one without, stepped in
// turns. Reports the medians and their ratio (issue 33: under a tenth).
void BM_Sleep(benchmark::State& state) {
  const int n = int(state.range(0));
  // An asleep sheet alone, an awake one (sleep off) alone, and the two side by side.
  World worlds[3];
  SheetId asleep;
  const auto add = [&](World& world, bool sleeps, float shift) {
    SheetDesc s = flatSheet(n);
    for (Vec3& p : s.positions) p.y = 5e-5f, p.x += shift;  // its half-thickness above the box
    s.systems |= kSystemBoxCollision;
    s.sleep = sleeps;
    SheetId id;
    must(world.addSheet(s, &id));
    return id;
  };
  const float beside = 0.01f * float(n) + 0.1f;
  asleep = add(worlds[0], true, 0);
  add(worlds[1], false, beside);
  SheetId besideAsleep = add(worlds[2], true, 0);
  add(worlds[2], false, beside);
  for (World& world : worlds) {
    must(world.addBox({{-1, -0.1f, -1}, {2 * float(n), 0, float(n)}, 0.5f, {}}, nullptr));
    for (int step = 0; step < 90; ++step) must(world.step(1.0f / 60.0f));
  }
  if (!worlds[0].measure(asleep).asleep || !worlds[2].measure(besideAsleep).asleep)
    return state.SkipWithError("the sheet did not fall asleep");
  std::vector<double> ms[3];
  for (auto _ : state)
    for (int k = 0; k < 3; ++k) {
      const auto start = std::chrono::steady_clock::now();
      must(worlds[k].step(1.0f / 60.0f));
      ms[k].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
  const double alone = median(ms[0]), awake = median(ms[1]), both = median(ms[2]);
  state.counters["ms_asleep"] = alone;
  state.counters["ms_awake"] = awake;
  state.counters["ratio"] = alone / awake;
  state.counters["ratio_beside"] = both / awake;  // an asleep sheet beside an awake one: about 1
}

// Refinement (SheetDesc::refine) at n x n on a box, with two corners pinned or none. The
// sizing pass: a step of a sheet with refinement on that finds nothing to split, against one
// with it off. A split: eight edges split (engine/src/refine.cpp's splitEdges, as a pass
// that chose them does) and the step after (with pins, it rebuilds the tethers), against a
// steady step of the same world.
void BM_Refine(benchmark::State& state) {
  const int n = int(state.range(0));
  const bool pinned = state.range(1) != 0;
  World worlds[2];  // refinement off, on
  SheetId ids[2];
  for (int k = 0; k < 2; ++k) {
    SheetDesc s = flatSheet(n);
    for (Vec3& p : s.positions) p.y = 5e-5f;
    s.systems |= kSystemBoxCollision;
    s.sleep = false;
    s.refine.enabled = k == 1;
    must(worlds[k].addSheet(s, &ids[k]));
    must(worlds[k].addBox({{-1, -0.1f, -1}, {float(n), 0, float(n)}, 0.5f, {}}, nullptr));
    const uint32_t corners[] = {0, uint32_t(n - 1)};
    if (pinned) must(worlds[k].pin(ids[k], corners));
    for (int step = 0; step < 10; ++step) must(worlds[k].step(1.0f / 60.0f));
  }
  const auto timed = [](auto&& f) {
    const auto start = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };
  std::vector<double> off, on, split;
  int round = 0;
  for (auto _ : state) {
    off.push_back(timed([&] { must(worlds[0].step(1.0f / 60.0f)); }));
    on.push_back(timed([&] { must(worlds[1].step(1.0f / 60.0f)); }));
    // Cell diagonals (the regular grid's), each cell split once: a row of them, 8 apart.
    std::vector<std::array<uint32_t, 2>> edges;
    const uint32_t row = uint32_t(2 + round % (n - 4)), shift = uint32_t(round / (n - 4));
    for (uint32_t c = 2 + shift; c + 1 < uint32_t(n) && edges.size() < 8; c += 8)
      edges.push_back({row * uint32_t(n) + c, (row + 1) * uint32_t(n) + c + 1});
    ++round;
    split.push_back(timed([&] {
      splitEdges(stateOf(worlds[0]), 0, edges);
      must(worlds[0].step(1.0f / 60.0f));
    }));
  }
  if (worlds[1].measure(ids[1]).refinements != 0) return state.SkipWithError("the flat sheet was refined");
  state.counters["ms_steady"] = median(off);
  state.counters["sizing_ratio"] = median(on) / median(off);
  state.counters["ms_split"] = median(split);
  state.counters["split_ratio"] = median(split) / median(off);
}

void sweep(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "threads", "variant"});
  for (int n : {11, 64, 128, 256, 512})
    for (int threads : {1, 2})
      for (int v : {kColoredSimd, kColoredScalar, kSerial, kColoredFlat}) {
        if (v == kSerial && threads > 1) continue;  // serial-gs is one thread by definition
        b->Args({n, threads, v});
      }
}

}  // namespace

BENCHMARK(BM_Step)->Apply(sweep)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ThreadSpeedup)->ArgName("n")->Arg(256)->Arg(512)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK(BM_Hitch)
    ->ArgNames({"n", "change"})
    ->ArgsProduct({{128, 256}, {kPin, kUnpin, kAddHandle, kRemoveHandle, kToPbd, kToSerial}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_Refine)->ArgNames({"n", "pinned"})->ArgsProduct({{64, 128}, {0, 1}})->Iterations(60)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sleep)->ArgName("n")->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
