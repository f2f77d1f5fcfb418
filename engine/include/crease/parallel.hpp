#pragma once
// A host's parallel-for, for hosts that run their own job system (World::setParallelFor).
#include <cstddef>

namespace crease {

// run(host, count, blockSize, body, context) must call body(context, begin, end) for
// disjoint blocks that cover [0, count), none longer than blockSize, on any threads and in
// any order, and return once all are done. The world's blocks are independent, so the
// result does not depend on how the host splits or schedules them.
struct ParallelFor {
  using Body = void (*)(void* context, size_t begin, size_t end);
  void (*run)(void* host, size_t count, size_t blockSize, Body body, void* context) = nullptr;
  void* host = nullptr;
};

}  // namespace crease
