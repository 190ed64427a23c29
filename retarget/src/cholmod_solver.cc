#include "cholmod_solver.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <numeric>

#include <dlfcn.h>

#include <cholmod.h>
#include <omp.h>

#include <Eigen/Core>

#include "scanimate/core/error.h"

namespace scanimate::retarget::internal {

namespace {

void SetBlasThreads(int count) {
  using SetThreads = void (*)(int);
  static const auto set_threads =
      reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (set_threads) set_threads(count);
}

}  // namespace

ScopedParallelBlas::ScopedParallelBlas() { SetBlasThreads(omp_get_num_procs()); }
ScopedParallelBlas::~ScopedParallelBlas() { SetBlasThreads(1); }

struct CholmodFactor::State {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  // Workspaces for cholmod_solve2, reused every call.
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  // The same for one column at a time (SolveEachColumn), kept apart so that
  // the wide set-up solves do not resize them.
  cholmod_dense* x1 = nullptr;
  cholmod_dense* y1 = nullptr;
  cholmod_dense* e1 = nullptr;
  int n = 0;

  State() { cholmod_start(&common); }
  ~State() {
    cholmod_free_dense(&x, &common);
    cholmod_free_dense(&y, &common);
    cholmod_free_dense(&e, &common);
    cholmod_free_dense(&x1, &common);
    cholmod_free_dense(&y1, &common);
    cholmod_free_dense(&e1, &common);
    cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
};

CholmodFactor::CholmodFactor(const Eigen::SparseMatrix<double>& A, FillReducingOrdering ordering,
                             const std::string& what)
    : state_(std::make_unique<State>()) {
  cholmod_common& c = state_->common;
  c.supernodal = CHOLMOD_SUPERNODAL;
  c.print = 0;
  switch (ordering) {
    case FillReducingOrdering::kAuto:
      // Both are analysed; CHOLMOD keeps the one with the smaller factor.
      c.nmethods = 2;
      c.method[0].ordering = CHOLMOD_AMD;
      c.method[1].ordering = CHOLMOD_METIS;
      break;
    case FillReducingOrdering::kAmd:
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_AMD;
      break;
    case FillReducingOrdering::kMetis:
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_METIS;
      break;
  }
  c.postorder = 1;

  Eigen::SparseMatrix<double> lower = A.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  cholmod_sparse view{};
  view.nrow = lower.rows();
  view.ncol = lower.cols();
  view.nzmax = lower.nonZeros();
  view.p = lower.outerIndexPtr();
  view.i = lower.innerIndexPtr();
  view.x = lower.valuePtr();
  view.stype = -1;  // symmetric, lower triangle stored
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;

  state_->n = static_cast<int>(A.rows());
  const ScopedParallelBlas parallel_blas;
  state_->factor = cholmod_analyze(&view, &c);
  if (state_->factor == nullptr) throw InputError(what + ": CHOLMOD analysis failed");
  cholmod_factorize(&view, state_->factor, &c);
  if (c.status == CHOLMOD_NOT_POSDEF) {
    throw InputError(what + ": matrix not positive definite (column " +
                     std::to_string(state_->factor->minor) + ")");
  }
  if (c.status < CHOLMOD_OK) {
    throw InputError(what + ": CHOLMOD factorisation failed (status " + std::to_string(c.status) +
                     ")");
  }
  const int selected_ordering = c.method[c.selected].ordering;
  ordering_name_ = selected_ordering == CHOLMOD_METIS ? "METIS"
                   : selected_ordering == CHOLMOD_AMD ? "AMD"
                                                      : "other";
  factor_nonzeros_ = c.lnz;
  // What each tried ordering would have given: the choice is by this fill.
  for (int k = 0; k < c.nmethods; ++k) {
    const int tried = c.method[k].ordering;
    char line[96];
    std::snprintf(line, sizeof(line), "%s%s %.2fM", k ? ", " : "",
                  tried == CHOLMOD_METIS ? "METIS"
                  : tried == CHOLMOD_AMD ? "AMD"
                                         : "other",
                  c.method[k].lnz / 1e6);
    orderings_tried_ += line;
  }
}

CholmodFactor::~CholmodFactor() = default;

int CholmodFactor::size() const { return state_->n; }

void CholmodFactor::Solve(const double* B, int num_columns, double* X) {
  cholmod_common& c = state_->common;
  const int n = state_->n;
  cholmod_dense b{};
  b.nrow = n;
  b.ncol = num_columns;
  b.nzmax = static_cast<size_t>(n) * num_columns;
  b.d = n;
  b.x = const_cast<double*>(B);
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  cholmod_solve2(CHOLMOD_A, state_->factor, &b, nullptr, &state_->x, nullptr, &state_->y,
                 &state_->e, &c);
  std::memcpy(X, state_->x->x, sizeof(double) * n * num_columns);
}

void CholmodFactor::SolveEachColumn(const double* B, int num_columns, double* X) {
  cholmod_common& c = state_->common;
  const int n = state_->n;
  for (int column = 0; column < num_columns; ++column) {
    cholmod_dense b{};
    b.nrow = n;
    b.ncol = 1;
    b.nzmax = n;
    b.d = n;
    b.x = const_cast<double*>(B + static_cast<size_t>(n) * column);
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    cholmod_solve2(CHOLMOD_A, state_->factor, &b, nullptr, &state_->x1, nullptr, &state_->y1,
                   &state_->e1, &c);
    std::memcpy(X + static_cast<size_t>(n) * column, state_->x1->x, sizeof(double) * n);
  }
}

std::unique_ptr<FloatSupernodalFactor> CholmodFactor::ToFloat(int num_threads) const {
  const cholmod_factor* L = state_->factor;
  const int n = static_cast<int>(L->n);
  const int* perm = static_cast<const int*>(L->Perm);
  const int* super = static_cast<const int*>(L->super);
  const int* pi = static_cast<const int*>(L->pi);
  const int* px = static_cast<const int*>(L->px);
  const int* s = static_cast<const int*>(L->s);
  const double* x = static_cast<const double*>(L->x);

  std::vector<FloatSupernodalFactor::Supernode> supernodes(L->nsuper);
  for (size_t k = 0; k < L->nsuper; ++k) {
    auto& node = supernodes[k];
    node.first_column = super[k];
    node.num_columns = super[k + 1] - super[k];
    node.num_rows = pi[k + 1] - pi[k];
    node.row_offset = pi[k];
    node.value_offset = px[k];
    node.top_rows_from = node.num_rows;
  }
  std::vector<int> rows(s, s + pi[L->nsuper]);
  std::vector<float> values(x, x + px[L->nsuper]);
  return std::make_unique<FloatSupernodalFactor>(n, std::vector<int>(perm, perm + n),
                                                 std::move(supernodes), std::move(rows),
                                                 std::move(values), num_threads);
}

// ---------------------------------------------------------------------------

namespace {
using RowMajorX3 = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using BlockMap = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
}  // namespace

FloatSupernodalFactor::FloatSupernodalFactor(int n, std::vector<int> permutation,
                                             std::vector<Supernode> supernodes,
                                             std::vector<int> rows, std::vector<float> values,
                                             int num_threads)
    : n_(n),
      permutation_(std::move(permutation)),
      supernodes_(std::move(supernodes)),
      rows_(std::move(rows)),
      values_(std::move(values)),
      num_threads_(std::max(1, num_threads)) {
  for (const auto& node : supernodes_) max_rows_ = std::max(max_rows_, node.num_rows);
  PartitionTree();
  active_threads_ = num_threads_;
  y_.assign(3 * static_cast<size_t>(n_), 0.f);
  spill_.assign(num_threads_, std::vector<float>(3 * static_cast<size_t>(n_), 0.f));
  scratch_.assign(num_threads_, std::vector<float>(3 * static_cast<size_t>(max_rows_), 0.f));
}

// Chooses which subtrees of the supernodal elimination tree each thread
// solves, and which supernodes above them are solved serially: starting from
// the roots, the largest subtree is split (its root moves to the serial top)
// while that lowers the estimated time, serial work + the busiest thread.
void FloatSupernodalFactor::PartitionTree() {
  const int num_supernodes = static_cast<int>(supernodes_.size());
  std::vector<int> column_supernode(n_);
  for (int k = 0; k < num_supernodes; ++k) {
    for (int j = 0; j < supernodes_[k].num_columns; ++j)
      column_supernode[supernodes_[k].first_column + j] = k;
  }
  std::vector<int> parent(num_supernodes, -1);
  std::vector<std::vector<int>> children(num_supernodes);
  std::vector<double> work(num_supernodes), subtree_work(num_supernodes);
  std::vector<int> first_descendant(num_supernodes);
  std::iota(first_descendant.begin(), first_descendant.end(), 0);
  std::vector<int> roots;
  for (int k = 0; k < num_supernodes; ++k) {
    const auto& node = supernodes_[k];
    work[k] = static_cast<double>(node.num_rows) * node.num_columns;
    subtree_work[k] += work[k];
    if (node.num_rows > node.num_columns) {
      parent[k] = column_supernode[rows_[node.row_offset + node.num_columns]];
      children[parent[k]].push_back(k);
      subtree_work[parent[k]] += subtree_work[k];
      first_descendant[parent[k]] = std::min(first_descendant[parent[k]], first_descendant[k]);
    } else {
      roots.push_back(k);
    }
  }
  const double total_work = std::accumulate(work.begin(), work.end(), 0.0);
  // The subtree ranges below rely on CHOLMOD's postordering (each subtree a
  // contiguous run of supernodes ending at its root); without it, go serial.
  std::vector<int> subtree_size(num_supernodes, 1);
  for (int k = 0; k < num_supernodes; ++k) {
    if (parent[k] >= 0) subtree_size[parent[k]] += subtree_size[k];
  }
  for (int k = 0; k < num_supernodes; ++k) {
    if ((parent[k] >= 0 && parent[k] <= k) || k - first_descendant[k] + 1 != subtree_size[k]) {
      num_threads_ = 1;
      break;
    }
  }

  // The frontier is kept sorted, largest subtree first: each step merges the
  // split root's children in (a full sort per step took a third of a
  // cached set-up on a scan of many components).
  const auto larger = [&](int a, int b) { return subtree_work[a] > subtree_work[b]; };
  std::vector<int> frontier = roots;
  std::stable_sort(frontier.begin(), frontier.end(), larger);
  std::vector<int> top;
  double top_work = 0;
  double best_cost = 1e300;
  std::vector<int> best_frontier, best_top;
  for (int step = 0; step < 4096 && !frontier.empty(); ++step) {
    // Greedy bin packing of the frontier's subtrees, largest first.
    std::vector<double> load(num_threads_, 0.0);
    for (int r : frontier) *std::min_element(load.begin(), load.end()) += subtree_work[r];
    const double cost = top_work + *std::max_element(load.begin(), load.end());
    if (cost < best_cost) {
      best_cost = cost;
      best_frontier = frontier;
      best_top = top;
    }
    if (num_threads_ == 1 || cost < 1.02 * total_work / num_threads_) break;
    // No later step can do better once the serial work alone, plus the
    // rest spread evenly, reaches the best: the top only grows. (Without
    // this the search ran all its steps on most meshes.)
    if (top_work + (total_work - top_work) / num_threads_ >= best_cost) break;
    const int split = frontier.front();
    frontier.erase(frontier.begin());
    top.push_back(split);
    top_work += work[split];
    const auto old_size = static_cast<std::ptrdiff_t>(frontier.size());
    frontier.insert(frontier.end(), children[split].begin(), children[split].end());
    std::stable_sort(frontier.begin() + old_size, frontier.end(), larger);
    std::inplace_merge(frontier.begin(), frontier.begin() + old_size, frontier.end(), larger);
  }

  std::vector<double> load(num_threads_, 0.0);
  thread_ranges_.assign(num_threads_, {});
  for (int r : best_frontier) {
    const int thread = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    load[thread] += subtree_work[r];
    thread_ranges_[thread].emplace_back(first_descendant[r], r);
    // Rows past the subtree root's last column belong to top supernodes.
    const int last_column = supernodes_[r].first_column + supernodes_[r].num_columns - 1;
    for (int k = first_descendant[r]; k <= r; ++k) {
      auto& node = supernodes_[k];
      const int* begin = rows_.data() + node.row_offset;
      node.top_rows_from =
          static_cast<int>(std::upper_bound(begin, begin + node.num_rows, last_column) - begin);
    }
  }
  for (auto& ranges : thread_ranges_) std::sort(ranges.begin(), ranges.end());
  top_supernodes_ = best_top;
  std::sort(top_supernodes_.begin(), top_supernodes_.end());
  top_columns_.clear();
  double serial_work = 0;
  for (int k : top_supernodes_) {
    serial_work += work[k];
    for (int j = 0; j < supernodes_[k].num_columns; ++j)
      top_columns_.push_back(supernodes_[k].first_column + j);
  }
  serial_fraction_ = total_work > 0 ? serial_work / total_work : 0;
}

// y[cols] = L11^-1 y[cols]; then y[rows] -= L21 y[cols], rows of top
// supernodes going to `spill` instead (another thread may own them).
void FloatSupernodalFactor::ForwardSupernode(int s, float* y, float* spill, float* scratch) const {
  const Supernode& node = supernodes_[s];
  const int nc = node.num_columns, nr = node.num_rows;
  const float* block = values_.data() + node.value_offset;
  Eigen::Map<RowMajorX3> y_cols(y + 3 * static_cast<size_t>(node.first_column), nc, 3);
  BlockMap diagonal(block, nc, nc, Eigen::OuterStride<>(nr));
  diagonal.triangularView<Eigen::Lower>().solveInPlace(y_cols);
  const int below = nr - nc;
  if (below == 0) return;
  BlockMap off_diagonal(block + nc, below, nc, Eigen::OuterStride<>(nr));
  Eigen::Map<RowMajorX3> update(scratch, below, 3);
  update.noalias() = off_diagonal * y_cols;
  const int* rows = rows_.data() + node.row_offset + nc;
  const int own = node.top_rows_from - nc;
  for (int i = 0; i < below; ++i) {
    float* target = (i < own ? y : spill) + 3 * static_cast<size_t>(rows[i]);
    target[0] -= update(i, 0);
    target[1] -= update(i, 1);
    target[2] -= update(i, 2);
  }
}

// y[cols] = L11^-T (y[cols] - L21^T y[rows]).
void FloatSupernodalFactor::BackwardSupernode(int s, float* y, float* scratch) const {
  const Supernode& node = supernodes_[s];
  const int nc = node.num_columns, nr = node.num_rows;
  const float* block = values_.data() + node.value_offset;
  Eigen::Map<RowMajorX3> y_cols(y + 3 * static_cast<size_t>(node.first_column), nc, 3);
  const int below = nr - nc;
  if (below > 0) {
    const int* rows = rows_.data() + node.row_offset + nc;
    Eigen::Map<RowMajorX3> gathered(scratch, below, 3);
    for (int i = 0; i < below; ++i) {
      const float* source = y + 3 * static_cast<size_t>(rows[i]);
      gathered(i, 0) = source[0];
      gathered(i, 1) = source[1];
      gathered(i, 2) = source[2];
    }
    BlockMap off_diagonal(block + nc, below, nc, Eigen::OuterStride<>(nr));
    y_cols.noalias() -= off_diagonal.transpose() * gathered;
  }
  BlockMap diagonal(block, nc, nc, Eigen::OuterStride<>(nr));
  diagonal.transpose().triangularView<Eigen::Upper>().solveInPlace(y_cols);
}

void FloatSupernodalFactor::Solve3(const double* B, double* X) {
  float* y = y_.data();
  for (int k = 0; k < n_; ++k) {
    const double* source = B + 3 * static_cast<size_t>(permutation_[k]);
    y[3 * k] = static_cast<float>(source[0]);
    y[3 * k + 1] = static_cast<float>(source[1]);
    y[3 * k + 2] = static_cast<float>(source[2]);
  }

  // Part p's subtrees are independent of every other part's; each part has
  // its own spill and scratch, whichever thread solves it.
#pragma omp parallel for num_threads(active_threads_) schedule(static, 1)
  for (int part = 0; part < num_threads_; ++part) {
    float* spill = spill_[part].data();
    float* scratch = scratch_[part].data();
    for (const auto& [first, last] : thread_ranges_[part]) {
      for (int s = first; s <= last; ++s) ForwardSupernode(s, y, spill, scratch);
    }
  }
  for (int column : top_columns_) {
    for (int thread = 0; thread < num_threads_; ++thread) {
      float* spill = spill_[thread].data() + 3 * static_cast<size_t>(column);
      for (int d = 0; d < 3; ++d) {
        y[3 * column + d] += spill[d];
        spill[d] = 0.f;
      }
    }
  }
  for (int s : top_supernodes_) ForwardSupernode(s, y, spill_[0].data(), scratch_[0].data());
  for (auto it = top_supernodes_.rbegin(); it != top_supernodes_.rend(); ++it)
    BackwardSupernode(*it, y, scratch_[0].data());
#pragma omp parallel for num_threads(active_threads_) schedule(static, 1)
  for (int part = 0; part < num_threads_; ++part) {
    float* scratch = scratch_[part].data();
    const auto& ranges = thread_ranges_[part];
    for (auto range = ranges.rbegin(); range != ranges.rend(); ++range) {
      for (int s = range->second; s >= range->first; --s) BackwardSupernode(s, y, scratch);
    }
  }

  for (int k = 0; k < n_; ++k) {
    double* target = X + 3 * static_cast<size_t>(permutation_[k]);
    target[0] = y[3 * k];
    target[1] = y[3 * k + 1];
    target[2] = y[3 * k + 2];
  }
}

}  // namespace scanimate::retarget::internal
