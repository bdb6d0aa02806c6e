// Allocation counting: replacement operator new (every form) and, outside
// sanitizer builds, malloc/calloc/realloc forwarding to glibc's __libc_*
// entry points; under ASan, the sanitizer runtime's allocation hooks.
#include <cstdlib>
#include <new>

#include "sidestep/hal/alloc_counter.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SIDESTEP_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SIDESTEP_ASAN 1
#endif
#endif

namespace {
thread_local bool t_counting = false;
thread_local std::int64_t t_count = 0;
inline void note() noexcept {
  if (t_counting) ++t_count;
}
}  // namespace

namespace sidestep::hal {
void alloc_count_start() noexcept {
  t_count = 0;
  t_counting = true;
}
std::int64_t alloc_count_stop() noexcept {
  t_counting = false;
  return t_count;
}
}  // namespace sidestep::hal

void* operator new(std::size_t n) {
  note();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note();
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return operator new(n, std::nothrow); }
void* operator new(std::size_t n, std::align_val_t a) {
  note();
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

// The C library's and the sanitizer's own names: reserved identifiers by design.
// NOLINTBEGIN(bugprone-reserved-identifier)
#ifdef SIDESTEP_ASAN
// The sanitizer runtime's hook API (<sanitizer/allocator_interface.h>, which
// gcc does not ship).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, std::size_t),
                                                         void (*)(const volatile void*));
namespace {
void malloc_hook(const volatile void*, std::size_t) { note(); }
void free_hook(const volatile void*) {}
const int g_installed = __sanitizer_install_malloc_and_free_hooks(malloc_hook, free_hook);
}  // namespace
#elif defined(SIDESTEP_ALLOC_WRAP)
// A static binary (the SocketCAN VM test): glibc's malloc.o cannot be
// replaced there, so the linker redirects every call instead
// (-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc).
extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void* __wrap_malloc(std::size_t n) {
  note();
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t n, std::size_t m) {
  note();
  return __real_calloc(n, m);
}
void* __wrap_realloc(void* p, std::size_t n) {
  note();
  return __real_realloc(p, n);
}
}
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  note();
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
}
#endif
// NOLINTEND(bugprone-reserved-identifier)
