// The recordings of real devices under tests/data/, read whole.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace sidestep::test {

using Bytes = std::vector<std::uint8_t>;

/// tests/data/sick/
inline const std::string kSickData = SIDESTEP_TEST_DATA_DIR "/sick/";

/// The bytes of a file; a missing file fails the calling test.
inline Bytes read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  EXPECT_TRUE(f.good()) << "cannot read " << path;
  return Bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

}  // namespace sidestep::test
