#pragma once
// For hosts on oneTBB: the world runs its parallel sweeps in the host's task arena. The only
// public header with a TBB type; <crease/crease.hpp> does not include it.
#include <tbb/task_arena.h>

#include "crease/world.hpp"

namespace crease {

// The arena must outlive the world (or the next setThreads / setParallelFor call).
Status setTaskArena(World& world, tbb::task_arena& arena);

}  // namespace crease
