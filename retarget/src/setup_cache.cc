#include "setup_cache.h"

#include <type_traits>

#include "scanimate/core/checked_file.h"

namespace scanimate::retarget::internal {

namespace {

// Bump when set-up computes anything differently: older files are then for
// "other inputs" and set up again.
constexpr std::uint32_t kVersion = 1;
constexpr std::string_view kMagic = "scanimate retarget set-up cache\n";

// FNV-1a, 64 bits: a few milliseconds over a 300 K-triangle scan's bytes.
class Hash {
 public:
  void Bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) value_ = (value_ ^ p[i]) * 0x100000001b3ull;
  }
  template <typename T>
  void Value(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    Bytes(&value, sizeof value);
  }
  template <typename Matrix>
  void Dense(const Matrix& m) {
    Value(static_cast<std::int64_t>(m.rows()));
    Value(static_cast<std::int64_t>(m.cols()));
    Bytes(m.data(), sizeof(typename Matrix::Scalar) * m.size());
  }
  void Text(std::string_view text) {
    Value(text.size());
    Bytes(text.data(), text.size());
  }
  std::uint64_t value() const { return value_; }

 private:
  std::uint64_t value_ = 0xcbf29ce484222325ull;
};

class Writer {
 public:
  template <typename T>
  void Value(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  template <typename T>
  void Array(const T* data, std::size_t count) {
    Value(static_cast<std::uint64_t>(count));
    out_.append(reinterpret_cast<const char*>(data), sizeof(T) * count);
  }
  void Text(std::string_view text) { Array(text.data(), text.size()); }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

struct Truncated {};

// Fields straight from the checked file into their vectors; Truncated when
// the file ends or is damaged (the reader's why() says which).
class Reader {
 public:
  explicit Reader(CheckedFileReader& in) : in_(in) {}
  template <typename T>
  T Value() {
    T value;
    Take(&value, sizeof value);
    return value;
  }
  std::uint64_t Count(std::size_t element_size) {
    const auto count = Value<std::uint64_t>();
    if (count > in_.remaining() / element_size) throw Truncated{};
    return count;
  }
  template <typename T>
  std::vector<T> Array() {
    std::vector<T> values(Count(sizeof(T)));
    Take(values.data(), sizeof(T) * values.size());
    return values;
  }
  std::string Text() {
    std::string text(Count(1), '\0');
    Take(text.data(), text.size());
    return text;
  }
  void Take(void* out, std::size_t size) {
    if (!in_.Read(out, size)) throw Truncated{};
  }

 private:
  CheckedFileReader& in_;
};

}  // namespace

std::uint64_t SetupCacheKey(const Mesh& target, const Mesh& template_reference,
                            const Correspondences& correspondences, const RetargetOptions& options,
                            int cores) {
  Hash hash;
  hash.Value(kVersion);
  hash.Dense(target.V);
  hash.Dense(target.F);
  hash.Dense(template_reference.V);
  hash.Dense(template_reference.F);
  hash.Text(CorrespondencesJson(correspondences));
  hash.Value(options.method);
  hash.Value(options.ordering);
  hash.Value(options.translation);
  hash.Value(options.body_scale);
  hash.Value(options.constraints);
  hash.Value(options.constraint_weight);
  hash.Value(options.num_threads);
  hash.Value(options.fast_tolerance);
  hash.Value(options.max_refinement_steps);
  hash.Value(cores);
  return hash.value();
}

std::string EncodeSetupCache(const SetupCache& cache) {
  Writer out;
  out.Array(kMagic.data(), kMagic.size());
  out.Value(kVersion);
  out.Value(cache.key);
  out.Value(static_cast<std::uint8_t>(cache.use_basis));
  out.Value(static_cast<std::uint8_t>(cache.use_float_poisson));
  out.Value(static_cast<std::int64_t>(cache.harmonic_basis.rows()));
  out.Value(static_cast<std::int64_t>(cache.harmonic_basis.cols()));
  out.Array(cache.harmonic_basis.data(), cache.harmonic_basis.size());
  out.Value(cache.factor_size);
  out.Array(cache.permutation.data(), cache.permutation.size());
  out.Array(cache.supernodes.data(), cache.supernodes.size());
  out.Array(cache.rows.data(), cache.rows.size());
  out.Array(cache.values.data(), cache.values.size());
  out.Value(cache.frame_threads);
  for (const std::string* text : {&cache.ordering, &cache.orderings_tried, &cache.frame_strategy,
                                  &cache.frame_strategy_reason})
    out.Text(*text);
  out.Value(cache.factor_nonzeros);
  out.Value(cache.float_solve_error);
  return out.Take();
}

std::optional<SetupCache> ReadSetupCacheFile(const std::filesystem::path& file, std::string* why) {
  CheckedFileReader in(file);
  try {
    Reader fields(in);
    if (fields.Text() != kMagic) {
      *why = "not a retarget set-up cache";
      return std::nullopt;
    }
    if (const auto version = fields.Value<std::uint32_t>(); version != kVersion) {
      *why =
          "version " + std::to_string(version) + ", this build reads " + std::to_string(kVersion);
      return std::nullopt;
    }
    SetupCache cache;
    cache.key = fields.Value<std::uint64_t>();
    cache.use_basis = fields.Value<std::uint8_t>() != 0;
    cache.use_float_poisson = fields.Value<std::uint8_t>() != 0;
    const auto rows = fields.Value<std::int64_t>(), cols = fields.Value<std::int64_t>();
    const std::uint64_t count = fields.Count(sizeof(float));
    if (rows < 0 || cols < 0 || static_cast<std::uint64_t>(rows * cols) != count) {
      *why = "corrupt (the harmonic basis's size)";
      return std::nullopt;
    }
    cache.harmonic_basis.resize(rows, cols);
    fields.Take(cache.harmonic_basis.data(), sizeof(float) * count);
    cache.factor_size = fields.Value<int>();
    cache.permutation = fields.Array<int>();
    cache.supernodes = fields.Array<FloatSupernodalFactor::Supernode>();
    cache.rows = fields.Array<int>();
    cache.values = fields.Array<float>();
    cache.frame_threads = fields.Value<int>();
    for (std::string* text : {&cache.ordering, &cache.orderings_tried, &cache.frame_strategy,
                              &cache.frame_strategy_reason})
      *text = fields.Text();
    cache.factor_nonzeros = fields.Value<double>();
    cache.float_solve_error = fields.Value<double>();
    if (!in.AtEnd()) throw Truncated{};
    // The factor's parts must index within each other: a file that passed
    // its checksum but was written by a faulty build must not crash a solve.
    const auto n = static_cast<std::size_t>(std::max(cache.factor_size, 0));
    bool consistent =
        cache.factor_size >= 0 && cache.permutation.size() == n && cache.frame_threads >= 1;
    for (int p : cache.permutation)
      consistent = consistent && p >= 0 && static_cast<std::size_t>(p) < n;
    for (const auto& node : cache.supernodes) {
      consistent =
          consistent && node.first_column >= 0 && node.num_columns > 0 &&
          node.num_rows >= node.num_columns && node.row_offset >= 0 && node.value_offset >= 0 &&
          static_cast<std::size_t>(node.first_column) +
                  static_cast<std::size_t>(node.num_columns) <=
              n &&
          static_cast<std::size_t>(node.row_offset) + static_cast<std::size_t>(node.num_rows) <=
              cache.rows.size() &&
          static_cast<std::size_t>(node.value_offset) +
                  static_cast<std::size_t>(node.num_rows) * node.num_columns <=
              cache.values.size();
    }
    for (int r : cache.rows) consistent = consistent && r >= 0 && static_cast<std::size_t>(r) < n;
    if (!consistent) {
      *why = "corrupt (the factor's indices)";
      return std::nullopt;
    }
    return cache;
  } catch (const Truncated&) {
    *why = in.why().empty() ? "corrupt (a field's size)" : in.why();
    return std::nullopt;
  }
}

}  // namespace scanimate::retarget::internal
