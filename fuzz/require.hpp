// The parser and session fuzz targets' invariant check: a broken invariant
// aborts the run (libFuzzer's finding), naming the target's file and line.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace sidestep::fuzz {

inline void require_at(bool c, const char* file, int line) {
  if (!c) {
    std::fprintf(stderr, "%s:%d: invariant broken\n", file, line);
    std::abort();
  }
}

}  // namespace sidestep::fuzz

#define require(c) ::sidestep::fuzz::require_at((c), __FILE__, __LINE__)
