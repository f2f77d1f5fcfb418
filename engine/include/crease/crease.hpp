#pragma once
// Everything a host needs: #include <crease/crease.hpp>. No Eigen or TBB types (a oneTBB host
// that passes its own arena also includes <crease/tbb_arena.hpp>).
#include "crease/grid.hpp"
#include "crease/parallel.hpp"
#include "crease/types.hpp"
#include "crease/world.hpp"
