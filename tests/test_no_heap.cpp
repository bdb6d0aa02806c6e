// One full control step (FK, distances, Jacobians, the law, the limits)
// allocates nothing. Two independent traps:
//  - Eigen's EIGEN_RUNTIME_NO_MALLOC check, armed around the call; the core is
//    compiled in this translation unit (SIDESTEP_NO_EXTERN_TEMPLATES) so the
//    check sees all of it;
//  - a count of every global operator new and every malloc/calloc/realloc
//    (sanitizer allocator hooks under ASan, glibc's __libc_malloc otherwise).
#define EIGEN_RUNTIME_NO_MALLOC
#define SIDESTEP_NO_EXTERN_TEMPLATES
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "sidestep/core/sidestep.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SIDESTEP_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SIDESTEP_ASAN 1
#endif
#endif

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
void note_allocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

void* operator new(std::size_t n) {
  note_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  note_allocation();
  if (void* p = std::aligned_alloc(static_cast<std::size_t>(a), (n + static_cast<std::size_t>(a) - 1) & ~(static_cast<std::size_t>(a) - 1))) return p;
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

#ifdef SIDESTEP_ASAN
// The sanitizer runtime's hook API (declared in <sanitizer/allocator_interface.h>,
// which gcc does not ship).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, std::size_t),
                                                          void (*)(const volatile void*));
namespace {
void asan_malloc_hook(const volatile void*, std::size_t) { note_allocation(); }
void asan_free_hook(const volatile void*) {}
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, asan_free_hook);
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  note_allocation();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  note_allocation();
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  note_allocation();
  return __libc_realloc(p, n);
}
}
#endif

namespace {

using V = Eigen::Vector3d;

TEST(NoHeap, TheCountersSeeAnAllocation) {
  // The trap itself must work, or the zero below proves nothing.
  g_allocations = 0;
  g_counting = true;
  void* p = std::malloc(64);
  int* q = new int(3);
  g_counting = false;
  std::free(p);
  delete q;
  EXPECT_GE(g_allocations.load(), 2);
}

template <typename S>
void full_step_allocates_nothing() {
  const auto model = sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800,
                                            sidestep::IiwaFlange::media_flange_electric);
  sidestep::AvoidanceParams<S> params;
  sidestep::ControllerState<S> state;
  sidestep::ObstacleSet<S> obstacles;
  sidestep::HumanSkeleton<S> pose, vel;
  pose.torso_bottom = {S(0.9), S(0), S(0.8)};
  pose.head_top = {S(0.9), S(0), S(1.6)};
  pose.shoulder = {sidestep::Vec3<S>(S(0.9), S(0.2), S(1.4)), sidestep::Vec3<S>(S(0.9), S(-0.2), S(1.4))};
  pose.elbow = {sidestep::Vec3<S>(S(0.7), S(0.2), S(1.2)), sidestep::Vec3<S>(S(0.6), S(-0.2), S(1.3))};
  pose.hand = {sidestep::Vec3<S>(S(0.5), S(0.2), S(1.1)), sidestep::Vec3<S>(S(0.45), S(-0.1), S(1.0))};
  vel.hand[1] = {S(-1), S(0), S(0)};
  ASSERT_TRUE(sidestep::human_capsules(pose, vel, sidestep::HumanDimensions<S>{}, obstacles));
  sidestep::StepInput<S, 7> in;
  in.q_rad << S(0), S(0.6), S(0), S(-1.2), S(0), S(1.0), S(0);
  in.qd_radps.setConstant(S(0.1));
  in.dt_s = S(0.001);
  in.goal_m = {S(0.5), S(0.1), S(0.6)};
  sidestep::StepOutput<S, 7> out;
  int k = 0;
  for (bool orientation : {false, true}) {
    params.keep_orientation = orientation;
    g_allocations = 0;
    g_counting = true;
    Eigen::internal::set_is_malloc_allowed(false);
    sidestep::StepStatus st = sidestep::StepStatus::ok;
    for (int n = 0; n < 100 && st == sidestep::StepStatus::ok; ++n, ++k) {
      in.t_s = S(k) * in.dt_s;
      st = sidestep::control_step(model, params, state, in, obstacles, out);
    }
    Eigen::internal::set_is_malloc_allowed(true);
    g_counting = false;
    ASSERT_EQ(st, sidestep::StepStatus::ok);
    EXPECT_LT(out.d_min_m, S(0.5)) << "the human is close: the repulsion branch ran";
    EXPECT_EQ(g_allocations.load(), 0);
  }
}

TEST(NoHeap, FullControlStepDouble) { full_step_allocates_nothing<double>(); }
TEST(NoHeap, FullControlStepFloat) { full_step_allocates_nothing<float>(); }

}  // namespace
