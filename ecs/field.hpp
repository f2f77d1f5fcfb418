#pragma once
// What a store's field is to the engine. Each store lists its fields once (forEachField), and
// permute, compact, snapshot and restore all walk that list, so none can miss a new field.
namespace crease {

enum class Field {
  kStructure,  // fixed by the world's structure, or scratch a substep rebuilds
  kState,      // changed by a step and kept across steps: snapshots and retaken steps hold it
};

}  // namespace crease
