#pragma once
// Sparse Cholesky back ends for the retarget solves: CHOLMOD's supernodal
// factor in double (the paper's direct method), and a single-precision copy
// of that factor with a tree-parallel triangular solve (the fast method).
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "scanimate/retarget/retargeter.h"

namespace scanimate::retarget::internal {

class FloatSupernodalFactor;

// OpenBLAS (CHOLMOD's BLAS here) keeps a pthread pool that spins after each
// call and starves the OpenMP threads of the per-frame work on a 2-core
// machine (measured: frames 3-10x slower, at random). While one of these is
// alive BLAS may use every core (factorisation, multi-column set-up solves);
// otherwise it gets one thread. Process-wide; a no-op without OpenBLAS.
class ScopedParallelBlas {
 public:
  ScopedParallelBlas();
  ~ScopedParallelBlas();
  ScopedParallelBlas(const ScopedParallelBlas&) = delete;
  ScopedParallelBlas& operator=(const ScopedParallelBlas&) = delete;
};

// A = L L^T for a symmetric positive definite A, factored once.
class CholmodFactor {
 public:
  // A: n by n, symmetric (both triangles stored or only the lower one).
  // Throws InputError when A is not positive definite.
  CholmodFactor(const Eigen::SparseMatrix<double>& A, FillReducingOrdering ordering,
                const std::string& what);
  ~CholmodFactor();
  CholmodFactor(const CholmodFactor&) = delete;
  CholmodFactor& operator=(const CholmodFactor&) = delete;

  int size() const;
  // B and X: n by num_columns, column-major. Reuses its workspace between
  // calls, but BLAS may allocate inside (set-up only).
  void Solve(const double* B, int num_columns, double* X);
  // The same, one column at a time: CHOLMOD then calls only the BLAS-2
  // kernels (dtrsv, dgemv), which take their buffers from the stack or
  // OpenBLAS's own pool. The BLAS-3 path does not: OpenBLAS's small-matrix
  // dgemm for SkylakeX/Cooperlake (chosen at run time by CPU) mallocs on every
  // call. This is the per-frame solve, allocation-free on every CPU kernel.
  void SolveEachColumn(const double* B, int num_columns, double* X);

  const std::string& ordering_name() const { return ordering_name_; }
  double factor_nonzeros() const { return factor_nonzeros_; }
  // Each ordering tried with the nonzeros of its factor, e.g. "AMD 11.8M, METIS 8.4M".
  const std::string& orderings_tried() const { return orderings_tried_; }

  // The factor in single precision, for FloatSupernodalFactor.
  std::unique_ptr<FloatSupernodalFactor> ToFloat(int num_threads) const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::string ordering_name_;
  std::string orderings_tried_;
  double factor_nonzeros_ = 0;
};

// Solves A X = B with a single-precision copy of a supernodal CHOLMOD factor,
// three right-hand sides at once (one per coordinate). Accurate to about 1e-6
// relative to the solution's size: callers refine with residuals in double.
// The elimination tree is split into subtrees of balanced work, one set per
// thread; the supernodes above them (the top separators) are done serially.
class FloatSupernodalFactor {
 public:
  struct Supernode {
    int first_column = 0;
    int num_columns = 0;
    int num_rows = 0;            // including the diagonal block's
    long long row_offset = 0;    // into rows_
    long long value_offset = 0;  // into values_ (column-major, num_rows by num_columns)
    int top_rows_from = 0;       // rows at or after this position belong to top supernodes
  };

  FloatSupernodalFactor(int n, std::vector<int> permutation, std::vector<Supernode> supernodes,
                        std::vector<int> rows, std::vector<float> values, int num_threads);

  int size() const { return n_; }
  // B, X: n by 3, row-major (one vertex per row), in the original ordering.
  void Solve3(const double* B, double* X);

  // The parts the tree was split into (the most threads a solve can use).
  int num_threads() const { return num_threads_; }
  // Threads a solve runs on, 1..num_threads(): the parts stay the same (so
  // does the result), fewer threads take several parts each.
  void set_active_threads(int threads) { active_threads_ = std::clamp(threads, 1, num_threads_); }
  // Fraction of the factor's work done serially above the parallel subtrees.
  double serial_fraction() const { return serial_fraction_; }
  // What it was built from (the set-up cache keeps them; supernodes'
  // top_rows_from are this partition's).
  const std::vector<int>& permutation() const { return permutation_; }
  const std::vector<Supernode>& supernodes() const { return supernodes_; }
  const std::vector<int>& rows() const { return rows_; }
  const std::vector<float>& values() const { return values_; }

 private:
  void PartitionTree();
  void ForwardSupernode(int s, float* y, float* spill, float* scratch) const;
  void BackwardSupernode(int s, float* y, float* scratch) const;

  int n_;
  std::vector<int> permutation_;  // factor row k is original row permutation_[k]
  std::vector<Supernode> supernodes_;
  std::vector<int> rows_;
  std::vector<float> values_;
  int num_threads_;
  int active_threads_ = 1;  // set to num_threads_ at construction
  int max_rows_ = 0;
  // Per thread: the supernode ranges [first, last] of its subtrees, ascending.
  std::vector<std::vector<std::pair<int, int>>> thread_ranges_;
  std::vector<int> top_supernodes_;  // ascending
  std::vector<int> top_columns_;
  double serial_fraction_ = 0;
  // Workspaces, reused by every solve.
  std::vector<float> y_;
  std::vector<std::vector<float>> spill_;    // per thread, n by 3
  std::vector<std::vector<float>> scratch_;  // per thread, max_rows by 3
};

}  // namespace scanimate::retarget::internal
