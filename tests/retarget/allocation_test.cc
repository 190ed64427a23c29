// Deform allocates nothing per frame: malloc is interposed in this test
// binary (glibc's __libc_malloc underneath) and counted around the calls.
// OpenBLAS picks its kernels by CPU at load time, so the test is also run
// again in child processes with each kernel family this CPU can execute
// forced through OPENBLAS_CORETYPE (one allocating kernel, SkylakeX's
// small-matrix dgemm, once failed only on AVX-512 machines).
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scanimate/retarget/retargeter.h"
#include "scanimate/retarget/suggest_markers.h"
#include "scanimate/sim/markers.h"
#include "scanimate/sim/shapes.h"

extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t count, size_t size);
extern "C" void* __libc_realloc(void* pointer, size_t size);
extern "C" void* __libc_memalign(size_t alignment, size_t size);

namespace {
std::atomic<long> allocations{0};
}

extern "C" void* malloc(size_t size) {
  ++allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(size_t count, size_t size) {
  ++allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* pointer, size_t size) {
  ++allocations;
  return __libc_realloc(pointer, size);
}
extern "C" int posix_memalign(void** out, size_t alignment, size_t size) {
  ++allocations;
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : 12;  // ENOMEM
}
extern "C" void* aligned_alloc(size_t alignment, size_t size) {
  ++allocations;
  return __libc_memalign(alignment, size);
}

namespace scanimate::retarget {
namespace {

TEST(RetargeterAllocation, DeformAllocatesNothingPerFrame) {
  const auto chain = sim::MakeChainTemplate(4, 1.0, 0.1, 6, 12);
  const Mesh target = sim::MakeTubeWithTriangles(0.15, 4.2, 8000);
  const auto correspondences =
      NearestTriangleCorrespondences(chain.mesh, target, sim::ChainMarkerTriangles(chain, 8));
  std::vector<Vertices> frames;
  for (const auto& pose : sim::GenerateChainMotion(4, 8, 25.0, 0.7, 3))
    frames.push_back(sim::PoseChain(chain, pose));
  for (RetargetMethod method : {RetargetMethod::kDirect, RetargetMethod::kFast}) {
    RetargetOptions options;
    options.method = method;
    Retargeter retargeter(target, chain.mesh, correspondences, options);
    Vertices out;
    retargeter.Deform(frames[0], &out);  // sizes the output, starts the threads
    retargeter.Deform(frames[1], &out);
    const long before = allocations.load();
    for (size_t k = 2; k < frames.size(); ++k) retargeter.Deform(frames[k], &out);
    EXPECT_EQ(allocations.load() - before, 0)
        << (method == RetargetMethod::kFast ? "fast" : "direct") << " method allocated";
  }
}

TEST(RetargeterAllocation, AFixedComponentAllocatesNothingPerFrameEither) {
  // The tube and a pedestal under it kept at rest (fixed_components).
  const auto chain = sim::MakeChainTemplate(4, 1.0, 0.1, 6, 12);
  const Mesh body = sim::MakeTubeWithTriangles(0.15, 4.2, 8000);
  Mesh pedestal = sim::MakeTube(0.4, 1.0, 6, 16);
  pedestal.V.col(1).array() -= 1.0;
  Mesh target;
  target.V.resize(body.V.rows() + pedestal.V.rows(), 3);
  target.V << body.V, pedestal.V;
  target.F.resize(body.F.rows() + pedestal.F.rows(), 3);
  target.F << body.F, (pedestal.F.array() + static_cast<int>(body.V.rows())).matrix();
  auto correspondences =
      NearestTriangleCorrespondences(chain.mesh, body, sim::ChainMarkerTriangles(chain, 8));
  correspondences.fixed_components = {{static_cast<int>(body.F.rows()), "pedestal"}};
  std::vector<Vertices> frames;
  for (const auto& pose : sim::GenerateChainMotion(4, 8, 25.0, 0.7, 3))
    frames.push_back(sim::PoseChain(chain, pose));
  for (RetargetMethod method : {RetargetMethod::kDirect, RetargetMethod::kFast}) {
    RetargetOptions options;
    options.method = method;
    Retargeter retargeter(target, chain.mesh, correspondences, options);
    Vertices out;
    retargeter.Deform(frames[0], &out);
    retargeter.Deform(frames[1], &out);
    const long before = allocations.load();
    for (size_t k = 2; k < frames.size(); ++k) retargeter.Deform(frames[k], &out);
    EXPECT_EQ(allocations.load() - before, 0)
        << (method == RetargetMethod::kFast ? "fast" : "direct") << " method allocated";
  }
}

// Runs this binary's per-frame test in a child with OPENBLAS_CORETYPE=core.
int RunWithCoreType(const char* core) {
  const pid_t child = fork();
  if (child == 0) {
    setenv("OPENBLAS_CORETYPE", core, 1);
    execl("/proc/self/exe", "allocation_test",
          "--gtest_filter=RetargeterAllocation.DeformAllocatesNothingPerFrame", nullptr);
    _exit(127);
  }
  int status = 0;
  waitpid(child, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(RetargeterAllocation, DeformAllocatesNothingWithEveryOpenBlasKernel) {
#if defined(__x86_64__)
  // Only kernel families whose instructions this CPU has (a forced kernel
  // the CPU lacks would die of SIGILL).
  __builtin_cpu_init();
  std::vector<const char*> cores = {"Prescott"};
  if (__builtin_cpu_supports("avx")) cores.push_back("Sandybridge");
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    cores.push_back("Haswell");
    cores.push_back("Zen");
  }
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl"))
    cores.push_back("SkylakeX");
  for (const char* core : cores)
    EXPECT_EQ(RunWithCoreType(core), 0) << "OPENBLAS_CORETYPE=" << core;
#else
  GTEST_SKIP() << "OpenBLAS kernel families are listed for x86-64 only";
#endif
}

}  // namespace
}  // namespace scanimate::retarget
