# x86-64-v2: SSE4.2, POPCNT, SSSE3 (every Intel since Nehalem, AMD since
# Bulldozer; Atom/Celeron IPCs included). No AVX, no FMA.
set(CMAKE_C_FLAGS_INIT "-march=x86-64-v2 -mtune=generic")
set(CMAKE_CXX_FLAGS_INIT "-march=x86-64-v2 -mtune=generic")
