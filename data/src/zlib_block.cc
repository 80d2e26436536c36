#include "zlib_block.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>

namespace homeo::data::detail {
namespace {

static_assert(std::endian::native == std::endian::little, "the shuffle below assumes little-endian doubles");

constexpr std::size_t kStoredMax = 65535;  // bytes per stored block (RFC 1951 3.2.4)

/// `code` of `len` bits, reversed: Huffman codes are sent most significant bit first into a
/// stream packed from the least significant bit (RFC 1951 3.1.1).
constexpr std::uint32_t Reverse(std::uint32_t code, int len) {
  std::uint32_t r = 0;
  for (int i = 0; i < len; ++i) r |= ((code >> i) & 1u) << (len - 1 - i);
  return r;
}

struct Code {
  std::uint32_t bits = 0;
  int len = 0;
};

/// Appends `bits` (least significant first) to a byte buffer; at most 25 bits per call.
class BitWriter {
 public:
  explicit BitWriter(unsigned char* p) : p_(p) {}
  void Put(std::uint32_t bits, int len) {
    acc_ |= static_cast<std::uint64_t>(bits) << n_;
    n_ += len;
    if (n_ >= 32) {
      const auto low = static_cast<std::uint32_t>(acc_);
      std::memcpy(p_, &low, 4);  // little-endian host (asserted above)
      p_ += 4;
      acc_ >>= 32;
      n_ -= 32;
    }
  }
  /// Writes the partial last byte; returns the end of the written bytes.
  unsigned char* Finish() {
    while (n_ > 0) {
      *p_++ = static_cast<unsigned char>(acc_ & 0xFFu);
      acc_ >>= 8;
      n_ -= 8;
    }
    n_ = 0;
    return p_;
  }

 private:
  unsigned char* p_;
  std::uint64_t acc_ = 0;
  int n_ = 0;
};

/// Stored blocks of `bytes[0..n)` at `p`; the last one final if `final_block`. Returns the end.
unsigned char* Stored(const unsigned char* bytes, std::size_t n, bool final_block, unsigned char* p) {
  do {
    const std::size_t len = std::min(n, kStoredMax);
    n -= len;
    *p++ = (final_block && n == 0) ? 1 : 0;  // BFINAL, BTYPE = 00, padding to the byte boundary
    p[0] = static_cast<unsigned char>(len & 0xFFu);
    p[1] = static_cast<unsigned char>(len >> 8);
    p[2] = static_cast<unsigned char>(~len & 0xFFu);
    p[3] = static_cast<unsigned char>((~len >> 8) & 0xFFu);
    p += 4;
    std::memcpy(p, bytes, len);
    p += len;
    bytes += len;
  } while (n > 0);
  return p;
}

std::size_t StoredSize(std::size_t n) { return n + 5 * std::max<std::size_t>(1, (n + kStoredMax - 1) / kStoredMax); }

/// Huffman code lengths (at most `limit` bits) for `freq`; symbols of frequency 0 get length 0.
/// At least two symbols must have a non-zero frequency, so that the code is complete (zlib's
/// inflater rejects incomplete codes). Where the optimal tree is deeper than `limit`, the
/// frequencies are halved (keeping every used symbol at least 1) until it is not: rare, and only
/// a little less than optimal.
void CodeLengths(std::vector<std::uint32_t> freq, int limit, std::vector<int>& len) {
  const std::size_t n = freq.size();
  len.assign(n, 0);
  std::vector<std::uint64_t> weight;
  std::vector<int> parent;
  for (;;) {
    // Nodes 0..n-1 are the symbols; internal nodes follow. Two sorted queues (leaves by weight,
    // internal nodes in creation order, which is also by weight) build the tree in O(n log n).
    std::vector<int> leaves;
    for (std::size_t s = 0; s < n; ++s)
      if (freq[s] > 0) leaves.push_back(static_cast<int>(s));
    std::stable_sort(leaves.begin(), leaves.end(), [&](int a, int b) {
      return freq[static_cast<std::size_t>(a)] < freq[static_cast<std::size_t>(b)];
    });
    weight.assign(n, 0);
    for (std::size_t s = 0; s < n; ++s) weight[s] = freq[s];
    parent.assign(n, -1);
    std::size_t li = 0, ii = n;
    auto take = [&]() {
      const bool leaf =
          li < leaves.size() && (ii >= weight.size() || weight[static_cast<std::size_t>(leaves[li])] <= weight[ii]);
      return leaf ? leaves[li++] : static_cast<int>(ii++);
    };
    for (std::size_t k = 1; k < leaves.size(); ++k) {
      const int a = take(), b = take();
      weight.push_back(weight[static_cast<std::size_t>(a)] + weight[static_cast<std::size_t>(b)]);
      parent.push_back(-1);
      parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(b)] = static_cast<int>(weight.size() - 1);
    }
    // Depths: parents come after their children, so walk the nodes from the root down.
    std::vector<int> depth(weight.size(), 0);
    for (std::size_t k = weight.size(); k-- > 0;)
      if (parent[k] >= 0) depth[k] = depth[static_cast<std::size_t>(parent[k])] + 1;
    int deepest = 0;
    for (std::size_t s = 0; s < n; ++s) {
      len[s] = freq[s] > 0 ? depth[s] : 0;
      deepest = std::max(deepest, len[s]);
    }
    if (deepest <= limit) return;
    for (auto& f : freq)
      if (f > 0) f = std::max<std::uint32_t>(1, f / 2);
  }
}

/// Canonical Huffman codes (RFC 1951 3.2.2) for `len`, bit-reversed for the stream.
void CanonicalCodes(const std::vector<int>& len, std::vector<Code>& codes) {
  int count[16] = {0};
  for (int l : len) ++count[l];
  count[0] = 0;
  std::uint32_t next[16] = {0}, code = 0;
  for (int bits = 1; bits < 16; ++bits) {
    code = (code + static_cast<std::uint32_t>(count[bits - 1])) << 1;
    next[bits] = code;
  }
  codes.assign(len.size(), Code{});
  for (std::size_t s = 0; s < len.size(); ++s)
    if (len[s] > 0) codes[s] = {Reverse(next[len[s]]++, len[s]), len[s]};
}

/// Lengths 3..258 as (length symbol − 257, extra bits, base).
struct LengthCode {
  int index = 0, extra = 0, base = 0;
};
LengthCode LengthOf(int length) {
  constexpr int base[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                            31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
  constexpr int extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  int k = 28;
  while (base[k] > length) --k;
  return {k, extra[k], base[k]};
}

/// One final dynamic-Huffman block (RFC 1951 3.2.7) of `bytes[0..n)`, n > 0: literals, and each
/// run of a repeated byte as matches at distance 1 (the only distance code). Returns the end.
unsigned char* DynamicRuns(const unsigned char* bytes, std::size_t n, std::vector<std::uint16_t>& tokens,
                           unsigned char* p) {
  // Tokens: 0..255 a literal, 256 + L a match of length L (3..258) at distance 1. At most one
  // token per byte; the buffer only grows.
  if (tokens.size() < n) tokens.resize(n);
  std::uint16_t* tok = tokens.data();
  std::vector<std::uint32_t> freq(286, 0);
  std::size_t i = 0;
  while (i < n) {
    const unsigned char b = bytes[i];
    *tok++ = b;
    ++freq[b];
    std::size_t j = i + 1;
    while (j < n && bytes[j] == b) ++j;
    std::size_t run = j - i - 1;
    while (run >= 3) {
      const auto len = static_cast<int>(std::min<std::size_t>(run, 258));
      *tok++ = static_cast<std::uint16_t>(256 + len);
      ++freq[static_cast<std::size_t>(257 + LengthOf(len).index)];
      run -= static_cast<std::size_t>(len);
    }
    freq[b] += static_cast<std::uint32_t>(run);
    for (; run > 0; --run) *tok++ = b;
    i = j;
  }
  const std::size_t ntokens = static_cast<std::size_t>(tok - tokens.data());
  freq[256] = 1;  // end of block
  std::vector<int> lit_len;
  CodeLengths(freq, 15, lit_len);
  std::vector<Code> lit;
  CanonicalCodes(lit_len, lit);
  int hlit = 286;
  while (hlit > 257 && lit_len[static_cast<std::size_t>(hlit - 1)] == 0) --hlit;

  // The code lengths (lit/len, then the one distance code of length 1), run-length coded with
  // the code-length alphabet: 16 = repeat the previous 3-6 times, 17/18 = 3-10/11-138 zeros.
  std::vector<int> lengths(lit_len.begin(), lit_len.begin() + hlit);
  lengths.push_back(1);
  struct ClToken {
    int sym, extra_bits, extra;
  };
  std::vector<ClToken> cl_tokens;
  std::vector<std::uint32_t> cl_freq(19, 0);
  for (std::size_t k = 0; k < lengths.size();) {
    const int l = lengths[k];
    std::size_t r = 1;
    while (k + r < lengths.size() && lengths[k + r] == l) ++r;
    std::size_t left = r;
    if (l == 0) {
      while (left >= 11) {
        const std::size_t c = std::min<std::size_t>(left, 138);
        cl_tokens.push_back({18, 7, static_cast<int>(c - 11)});
        left -= c;
      }
      if (left >= 3) {
        cl_tokens.push_back({17, 3, static_cast<int>(left - 3)});
        left = 0;
      }
    } else {
      cl_tokens.push_back({l, 0, 0});
      --left;
      while (left >= 3) {
        const std::size_t c = std::min<std::size_t>(left, 6);
        cl_tokens.push_back({16, 2, static_cast<int>(c - 3)});
        left -= c;
      }
    }
    for (; left > 0; --left) cl_tokens.push_back({l, 0, 0});
    k += r;
  }
  for (const auto& t : cl_tokens) ++cl_freq[static_cast<std::size_t>(t.sym)];
  int used = 0;
  for (auto f : cl_freq) used += f > 0 ? 1 : 0;
  if (used < 2) cl_freq[cl_freq[0] > 0 ? 1 : 0] = 1;  // a complete code needs two symbols
  std::vector<int> cl_len;
  CodeLengths(cl_freq, 7, cl_len);
  std::vector<Code> cl;
  CanonicalCodes(cl_len, cl);
  constexpr int kOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  int hclen = 19;
  while (hclen > 4 && cl_len[static_cast<std::size_t>(kOrder[hclen - 1])] == 0) --hclen;

  BitWriter w(p);
  w.Put(0b101, 3);  // BFINAL = 1, BTYPE = 10 (dynamic Huffman codes)
  w.Put(static_cast<std::uint32_t>(hlit - 257), 5);
  w.Put(0, 5);  // HDIST: one distance code
  w.Put(static_cast<std::uint32_t>(hclen - 4), 4);
  for (int k = 0; k < hclen; ++k) w.Put(static_cast<std::uint32_t>(cl_len[static_cast<std::size_t>(kOrder[k])]), 3);
  for (const auto& t : cl_tokens) {
    const Code& c = cl[static_cast<std::size_t>(t.sym)];
    w.Put(c.bits, c.len);
    if (t.extra_bits > 0) w.Put(static_cast<std::uint32_t>(t.extra), t.extra_bits);
  }
  // One code per token: a literal's, or a match's length symbol with its extra bits and then the
  // distance code "0" (one bit: distance 1).
  std::array<Code, 256 + 259> code{};
  for (int c = 0; c < 256; ++c) code[static_cast<std::size_t>(c)] = lit[static_cast<std::size_t>(c)];
  for (int len = 3; len <= 258; ++len) {
    const LengthCode lc = LengthOf(len);
    const Code& c = lit[static_cast<std::size_t>(257 + lc.index)];
    if (c.len == 0) continue;  // never used
    code[static_cast<std::size_t>(256 + len)] = {c.bits | (static_cast<std::uint32_t>(len - lc.base) << c.len),
                                                 c.len + lc.extra + 1};
  }
  for (std::size_t k = 0; k < ntokens; ++k) {
    const Code& c = code[tokens[k]];
    w.Put(c.bits, c.len);
  }
  w.Put(lit[256].bits, lit[256].len);
  return w.Finish();
}

}  // namespace

std::size_t EncodeShuffledDoubles(const double* values, std::size_t n, std::vector<unsigned char>& shuffled,
                                  std::vector<unsigned char>& out) {
  const std::size_t total = n * sizeof(double);
  if (shuffled.size() < total) shuffled.resize(total);
  unsigned char* planes = shuffled.data();
  // Eight elements at a time: a byte transpose of eight words, then one 8-byte store per plane.
  // (Single-byte stores to the eight planes, 4 KiB-multiples apart, alias in the cache.)
  std::size_t e = 0;
  for (; e + 8 <= n; e += 8) {
    std::uint64_t v[8];
    std::memcpy(v, values + e, sizeof v);
    // Transpose the 8×8 byte matrix (row j: element j's bytes) by swapping its off-diagonal
    // blocks of 4×4, then 2×2, then 1×1 bytes; afterwards word k holds byte k of each element.
    for (std::size_t j = 0; j < 4; ++j) {
      const std::uint64_t a = v[j], b = v[j + 4];
      v[j] = (a & 0x00000000FFFFFFFFull) | (b << 32);
      v[j + 4] = (a >> 32) | (b & 0xFFFFFFFF00000000ull);
    }
    for (std::size_t j : {0, 1, 4, 5}) {
      const std::uint64_t a = v[j], b = v[j + 2];
      v[j] = (a & 0x0000FFFF0000FFFFull) | ((b & 0x0000FFFF0000FFFFull) << 16);
      v[j + 2] = ((a >> 16) & 0x0000FFFF0000FFFFull) | (b & 0xFFFF0000FFFF0000ull);
    }
    for (std::size_t j : {0, 2, 4, 6}) {
      const std::uint64_t a = v[j], b = v[j + 1];
      v[j] = (a & 0x00FF00FF00FF00FFull) | ((b & 0x00FF00FF00FF00FFull) << 8);
      v[j + 1] = ((a >> 8) & 0x00FF00FF00FF00FFull) | (b & 0xFF00FF00FF00FF00ull);
    }
    for (std::size_t k = 0; k < 8; ++k) std::memcpy(planes + k * n + e, &v[k], sizeof v[k]);
  }
  for (; e < n; ++e) {
    std::uint64_t v;
    std::memcpy(&v, values + e, sizeof v);
    for (std::size_t k = 0; k < 8; ++k) planes[k * n + e] = static_cast<unsigned char>(v >> (8 * k));
  }
  const std::size_t low = 6 * n, high = total - low;
  // Worst case: stored low planes, then the larger of the two encodings of the high planes (a
  // literal takes at most 15 bits, a match at most 21 for 3 or more bytes; the code-length
  // header at most 17 + 19·3 + 287·14 bits < 520 bytes), plus the zlib header and checksum.
  const std::size_t bound = 2 + StoredSize(low) + std::max(StoredSize(high), high * 15 / 8 + 1024) + 4;
  if (out.size() < bound) out.resize(bound);  // grown only: no zero-fill of kept space
  unsigned char* p = out.data();
  *p++ = 0x78;  // CMF: deflate, 32 KiB window
  *p++ = 0x01;  // FLG: no dictionary, check bits so that 0x7801 % 31 == 0
  thread_local std::vector<std::uint16_t> tokens;
  if (high == 0) {
    p = Stored(planes, low, true, p);  // also the empty stream's one empty block
  } else {
    p = Stored(planes, low, false, p);
    unsigned char* const top = p;
    p = DynamicRuns(planes + low, high, tokens, top);
    if (static_cast<std::size_t>(p - top) > StoredSize(high)) p = Stored(planes + low, high, true, top);
  }
  const auto adler = static_cast<std::uint32_t>(adler32_z(1, planes, total));
  *p++ = static_cast<unsigned char>(adler >> 24);
  *p++ = static_cast<unsigned char>(adler >> 16);
  *p++ = static_cast<unsigned char>(adler >> 8);
  *p++ = static_cast<unsigned char>(adler);
  return static_cast<std::size_t>(p - out.data());
}

}  // namespace homeo::data::detail
