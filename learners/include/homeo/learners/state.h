#pragma once
// The mutable state of a learner as a byte string, for mid-run checkpoints of learning runs: at an
// episode boundary the agent and its task are saved, and later restored into a freshly built
// agent and task of the same configuration, so that the continued run is bit-identical to one that
// was never interrupted.
//
// One visiting function per class lists its state for both directions:
//
//   void VisitState(StateArchive& a) { a.Tag("my_class"); a(weights_); a(trace_); a(count_); }
//
// A saver (StateArchive::Saver()) appends each visited value to its blob; a loader
// (StateArchive::Loader(blob)) reads the values back into the same members, in the same order.
//
// Format: the magic "HOMEOSTA", a format version, then one record per visited value: a one-byte
// type tag and the value, little-endian. Doubles are their exact 64-bit pattern (NaN payloads and
// −0 survive); matrices and vectors carry their shape; Tag() records a section name. A blob of
// another layout is refused (a wrong tag, section name or shape throws std::runtime_error) rather
// than misread, and so is a truncated one. Loading writes into the existing objects: a matrix
// whose shape differs from the object's current one is an error (Resizable() for members whose
// size legitimately varies), so pointers into loaded members (NamedMatrix lists) stay valid.

#include <Eigen/Dense>
#include <bit>
#include <concepts>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "homeo/core/rng.h"

namespace homeo::learners {

class StateArchive {
 public:
  static constexpr std::string_view kMagic = "HOMEOSTA";
  static constexpr std::uint32_t kVersion = 1;

  /// An archive that writes: visit the objects, then take Blob().
  static StateArchive Saver() {
    StateArchive a(false);
    a.bytes_.append(kMagic);
    a.PutU(kVersion, 4);
    return a;
  }
  /// An archive that reads `blob` (from Saver().Blob()): visit the same objects in the same order,
  /// then call Done(). Throws std::runtime_error unless the blob starts with the magic and version.
  static StateArchive Loader(std::string blob) {
    StateArchive a(true);
    a.bytes_ = std::move(blob);
    if (a.bytes_.size() < kMagic.size() || std::string_view(a.bytes_).substr(0, kMagic.size()) != kMagic)
      throw std::runtime_error("StateArchive: not a state blob (no \"HOMEOSTA\" magic)");
    a.pos_ = kMagic.size();
    const auto version = a.GetU(4);
    if (version != kVersion)
      throw std::runtime_error("StateArchive: state format version " + std::to_string(version) + ", expected " +
                               std::to_string(kVersion));
    return a;
  }

  bool loading() const { return loading_; }
  /// The saved bytes (saver).
  const std::string& Blob() const {
    if (loading_) throw std::logic_error("StateArchive::Blob: a loader has no blob to give");
    return bytes_;
  }
  /// The loader has read everything: throws std::runtime_error if bytes remain.
  void Done() const {
    if (loading_ && pos_ != bytes_.size())
      throw std::runtime_error("StateArchive: " + std::to_string(bytes_.size() - pos_) +
                               " bytes left over after loading (the blob holds more state than the object)");
  }

  /// A section name: saved as is; on load it must match (a blob of another class or kind is refused).
  void Tag(std::string_view name) {
    if (!loading_) {
      PutTag(kTagName);
      PutU(name.size(), 4);
      bytes_.append(name);
      return;
    }
    Expect(kTagName, "section name");
    const auto n = static_cast<std::size_t>(GetU(4));
    Need(n);
    const std::string_view found(bytes_.data() + pos_, n);
    if (found != name)
      throw std::runtime_error("StateArchive: expected state of \"" + std::string(name) + "\", found \"" +
                               std::string(found) + "\"");
    pos_ += n;
  }

  void operator()(double& v) {
    Record(kTagDouble, "double");
    Bits(v);
  }
  void operator()(bool& v) {
    Record(kTagBool, "bool");
    if (!loading_) {
      PutU(v ? 1 : 0, 1);
      return;
    }
    const auto b = GetU(1);
    if (b > 1) throw std::runtime_error("StateArchive: a bool is stored as " + std::to_string(b));
    v = b == 1;
  }
  /// Any integer type but bool: stored in 64 bits; on load it must fit the member's type.
  template <std::integral T>
  requires(!std::same_as<T, bool>) void operator()(T& v) {
    if constexpr (std::is_signed_v<T>) {
      Record(kTagInt, "signed integer");
      if (!loading_) {
        PutU(static_cast<std::uint64_t>(static_cast<std::int64_t>(v)), 8);
        return;
      }
      const auto s = static_cast<std::int64_t>(GetU(8));
      if (s < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
          s > static_cast<std::int64_t>(std::numeric_limits<T>::max()))
        throw std::runtime_error("StateArchive: integer " + std::to_string(s) + " does not fit its member");
      v = static_cast<T>(s);
    } else {
      Record(kTagUint, "unsigned integer");
      if (!loading_) {
        PutU(static_cast<std::uint64_t>(v), 8);
        return;
      }
      const std::uint64_t u = GetU(8);
      if (u > static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
        throw std::runtime_error("StateArchive: integer " + std::to_string(u) + " does not fit its member");
      v = static_cast<T>(u);
    }
  }
  /// An enumeration, by its underlying value (the loaded value is not checked against the enumerators:
  /// callers that need that check it).
  template <class E>
  requires std::is_enum_v<E>
  void operator()(E& v) {
    auto u = static_cast<std::underlying_type_t<E>>(v);
    (*this)(u);
    v = static_cast<E>(u);
  }

  /// A matrix of fixed shape: on load the stored shape must be the member's.
  void operator()(Eigen::MatrixXd& m) { Matrix(m, false); }
  void operator()(Eigen::VectorXd& v) { Vector(v, false); }
  /// A matrix or vector whose size varies during a run (e.g. empty before the first step): on load it
  /// takes the stored shape (its storage may be reallocated, so nothing may point into it).
  void Resizable(Eigen::MatrixXd& m) { Matrix(m, true); }
  void Resizable(Eigen::VectorXd& v) { Vector(v, true); }

  /// Lists of fixed length: on load the stored length must be the member's.
  void operator()(std::vector<double>& v) {
    Record(kTagDoubles, "list of doubles");
    Length(v.size(), "list of doubles");
    for (double& d : v) Bits(d);
  }
  void operator()(std::vector<bool>& v) {
    Record(kTagBools, "list of bools");
    Length(v.size(), "list of bools");
    for (std::size_t i = 0; i < v.size(); ++i) {
      bool b = v[i];
      if (!loading_) {
        PutU(b ? 1 : 0, 1);
        continue;
      }
      const auto u = GetU(1);
      if (u > 1) throw std::runtime_error("StateArchive: a bool is stored as " + std::to_string(u));
      v[i] = u == 1;
    }
  }

  /// A generator's whole state (its words and the pending Box-Muller spare).
  void operator()(Rng& rng) {
    Record(kTagRng, "random number generator");
    rng.VisitState(*this);
  }

 private:
  enum Type : unsigned char {
    kTagName = 1,
    kTagDouble,
    kTagBool,
    kTagInt,
    kTagUint,
    kTagMatrix,
    kTagVector,
    kTagDoubles,
    kTagBools,
    kTagRng,
  };

  explicit StateArchive(bool loading) : loading_(loading) {}

  void PutTag(Type t) { bytes_.push_back(static_cast<char>(t)); }
  void PutU(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes_.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  }
  void Need(std::size_t n) const {
    if (bytes_.size() - pos_ < n)
      throw std::runtime_error("StateArchive: truncated blob (" + std::to_string(n) + " bytes needed at offset " +
                               std::to_string(pos_) + " of " + std::to_string(bytes_.size()) + ")");
  }
  std::uint64_t GetU(int n) {
    Need(static_cast<std::size_t>(n));
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i)
      v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[pos_ + i])) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  void Expect(Type t, const char* what) {
    Need(1);
    const auto found = static_cast<unsigned char>(bytes_[pos_]);
    if (found != t)
      throw std::runtime_error("StateArchive: expected a " + std::string(what) + " at offset " + std::to_string(pos_) +
                               ", found type tag " + std::to_string(found) + " (a blob of another layout)");
    ++pos_;
  }
  void Record(Type t, const char* what) {
    if (loading_)
      Expect(t, what);
    else
      PutTag(t);
  }
  void Bits(double& d) {
    if (!loading_)
      PutU(std::bit_cast<std::uint64_t>(d), 8);
    else
      d = std::bit_cast<double>(GetU(8));
  }
  void Length(std::size_t n, const char* what) {
    if (!loading_) {
      PutU(n, 8);
      return;
    }
    const std::uint64_t found = GetU(8);
    if (found != n)
      throw std::runtime_error("StateArchive: " + std::string(what) + " of length " + std::to_string(n) +
                               " expected, found " + std::to_string(found));
  }
  std::pair<Eigen::Index, Eigen::Index> Shape(Eigen::Index rows, Eigen::Index cols) {
    if (!loading_) {
      PutU(static_cast<std::uint64_t>(rows), 8);
      PutU(static_cast<std::uint64_t>(cols), 8);
      return {rows, cols};
    }
    const std::uint64_t r = GetU(8), c = GetU(8);
    constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max());
    if (r > kMax || c > kMax || (r != 0 && c > (bytes_.size() - pos_) / 8 / r))
      throw std::runtime_error("StateArchive: truncated blob or bad shape " + std::to_string(r) + "x" +
                               std::to_string(c) + " at offset " + std::to_string(pos_));
    return {static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)};
  }
  static std::string ShapeText(Eigen::Index r, Eigen::Index c) { return std::to_string(r) + "x" + std::to_string(c); }
  void Matrix(Eigen::MatrixXd& m, bool resizable) {
    Record(kTagMatrix, "matrix");
    const auto [r, c] = Shape(m.rows(), m.cols());
    if (loading_ && (r != m.rows() || c != m.cols())) {
      if (!resizable)
        throw std::runtime_error("StateArchive: matrix of shape " + ShapeText(m.rows(), m.cols()) +
                                 " expected, found " + ShapeText(r, c));
      m.resize(r, c);
    }
    for (Eigen::Index i = 0; i < m.size(); ++i) Bits(m.data()[i]);
  }
  void Vector(Eigen::VectorXd& v, bool resizable) {
    Record(kTagVector, "vector");
    const auto [r, c] = Shape(v.size(), 1);
    if (loading_ && c != 1) throw std::runtime_error("StateArchive: a vector is stored with " + ShapeText(r, c));
    if (loading_ && r != v.size()) {
      if (!resizable)
        throw std::runtime_error("StateArchive: vector of size " + std::to_string(v.size()) + " expected, found " +
                                 std::to_string(r));
      v.resize(r);
    }
    for (Eigen::Index i = 0; i < v.size(); ++i) Bits(v.data()[i]);
  }

  bool loading_;
  std::string bytes_;
  std::size_t pos_ = 0;
};

}  // namespace homeo::learners
