#pragma once
// Run-time choice of the vector path: the AVX2 sweeps are compiled for every x86-64 build
// (their file alone is built with -mavx2) and used only where the CPU has AVX2.
namespace crease {

bool cpuHasAvx2();

}  // namespace crease
