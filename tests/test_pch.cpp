// The translation unit that owns the tests' precompiled header (tests/CMakeLists.txt).
#include <gtest/gtest.h>
