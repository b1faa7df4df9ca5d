#include "geometry/marker/stag.hpp"

#include <bit>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string_view>

#include "rt/invariant.hpp"

namespace platehand::geometry::marker::stag {

namespace detail {
std::string_view codebook_text(int hd);  // stag_codebooks.cpp, generated
}

namespace {
constexpr Codeword kMask = (Codeword{1} << kBits) - 1;
constexpr double kPi = 3.14159265358979323846;
}  // namespace

int library_distance(const std::string& name) noexcept {
  static constexpr std::pair<const char*, int> kNames[] = {{"stag_hd11", 11}, {"stag_hd13", 13}, {"stag_hd15", 15},
                                                           {"stag_hd17", 17}, {"stag_hd19", 19}, {"stag_hd21", 21},
                                                           {"stag_hd23", 23}};
  for (const auto& [n, d] : kNames)
    if (name == n) return d;
  return 0;
}

Codeword rotate(Codeword code, int quarters) noexcept {
  const int s = ((quarters % 4) + 4) % 4 * kBitsPerQuarter;
  if (s == 0) return code & kMask;
  return ((code << s) | (code >> (kBits - s))) & kMask;
}

int hamming(Codeword a, Codeword b) noexcept { return std::popcount((a ^ b) & kMask); }

Codebook::Codebook(int distance) : distance_(distance) {
  const std::string_view text = detail::codebook_text(distance);
  if (text.empty()) throw std::invalid_argument("no STag library HD" + std::to_string(distance) + " (11, 13, ... 23)");
  std::size_t line = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view word = text.substr(pos, end - pos);
    if (!word.empty() && word.back() == '\r') word.remove_suffix(1);
    pos = end + 1;
    ++line;
    if (word.empty()) continue;
    // The codebooks are embedded at build time: a bad line is a broken build, not input.
    PLATEHAND_DEMAND_WHY(word.size() == kBits, "an embedded STag codeword is not 48 characters");
    Codeword c = 0;
    for (std::size_t i = 0; i < word.size(); ++i) {
      PLATEHAND_DEMAND_WHY(word[i] == '0' || word[i] == '1', "an embedded STag codeword is not 0/1");
      if (word[i] == '1') c |= Codeword{1} << i;
    }
    codes_.push_back(c);
  }
  rotated_.reserve(codes_.size() * 4);
  for (const Codeword c : codes_)
    for (int q = 0; q < 4; ++q) rotated_.push_back(rotate(c, q));
}

std::optional<Match> Codebook::match(Codeword read) const noexcept {
  // The nearest codeword in any rotation. The distance holds between the codewords as
  // listed, not between one and another's rotation (HD21: 14 bits apart at the closest),
  // so two can both lie within the radius of a damaged read: a tie is no match.
  const int radius = correction_radius();
  std::optional<Match> best;
  bool tie = false;
  for (std::size_t k = 0; k < rotated_.size(); ++k) {
    const int d = hamming(read, rotated_[k]);
    if (d > radius) continue;
    if (!best || d < best->distance) {
      best = Match{static_cast<int>(k / 4), static_cast<int>(k % 4), d};
      tie = false;
    } else if (d == best->distance) {
      tie = true;
    }
  }
  if (tie) return std::nullopt;
  return best;
}

const Codebook& codebook(const std::string& name) {
  const int d = library_distance(name);
  if (d == 0) throw std::invalid_argument("'" + name + "' is not an STag library (stag_hd11, stag_hd13, ... stag_hd23)");
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<const Codebook>> books;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& book = books[d];
  if (!book) book = std::make_unique<const Codebook>(d);
  return *book;
}

const std::array<SquarePoint, kBits>& bit_centres() noexcept {
  // (r, theta) of the twelve bits of a quarter: r as a fraction of the code circle's
  // diameter, theta in radians (the published geometry).
  static constexpr double kR[12] = {0.088363142525988, 0.206935928182607, 0.206935928182607, 0.313672146827381,
                                    0.327493143484516, 0.327493143484516, 0.313672146827381, 0.437421957035861,
                                    0.437226762361658, 0.430628029742607, 0.437226762361658, 0.437421957035861};
  static constexpr double kT[12] = {0.785398163397448,
                                    0.459275804122858,
                                    kPi / 2 - 0.459275804122858,
                                    0.200579720495241,
                                    0.591687617505840,
                                    kPi / 2 - 0.591687617505840,
                                    kPi / 2 - 0.200579720495241,
                                    0.145724938287167,
                                    0.433363129825345,
                                    0.785398163397448,
                                    kPi / 2 - 0.433363129825345,
                                    kPi / 2 - 0.145724938287167};
  static const std::array<SquarePoint, kBits> centres = [] {
    std::array<SquarePoint, kBits> c{};
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 12; ++j) {
        const double a = kT[j] + k * kPi / 2;
        // The code circle's frame spans [0, 1]; the code circle is 2 * kCodeRadius of S.
        const double x = 0.5 + kR[j] * std::cos(a), y = 0.5 - kR[j] * std::sin(a);
        c[static_cast<std::size_t>(12 * k + j)] = {0.5 + 2 * kCodeRadius * (x - 0.5), 0.5 + 2 * kCodeRadius * (y - 0.5)};
      }
    return c;
  }();
  return centres;
}

const std::array<SquarePoint, 12>& known_black() noexcept {
  // Three per corner, well inside the square and well outside the disc (0.4 from the centre).
  static const std::array<SquarePoint, 12> points = [] {
    std::array<SquarePoint, 12> p{};
    const SquarePoint base[3] = {{0.08, 0.08}, {0.17, 0.08}, {0.08, 0.17}};
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 3; ++j) {
        SquarePoint q = base[j];
        if (k == 1 || k == 2) q.u = 1 - q.u;
        if (k == 2 || k == 3) q.v = 1 - q.v;
        p[static_cast<std::size_t>(3 * k + j)] = q;
      }
    return p;
  }();
  return points;
}

const std::array<SquarePoint, 12>& known_white() noexcept {
  // In the plain ring, between the code's dots and the disc's edge.
  static const std::array<SquarePoint, 12> points = [] {
    std::array<SquarePoint, 12> p{};
    const double r = 0.5 * (kCodeRadius + kDiscRadius);
    for (int k = 0; k < 12; ++k) {
      const double a = (k + 0.5) * kPi / 6;
      p[static_cast<std::size_t>(k)] = {0.5 + r * std::cos(a), 0.5 - r * std::sin(a)};
    }
    return p;
  }();
  return points;
}

bool is_black(Codeword code, double u, double v) noexcept {
  if (u < 0 || v < 0 || u >= 1 || v >= 1) return false;  // quiet zone
  const double du = u - 0.5, dv = v - 0.5;
  if (du * du + dv * dv >= kDiscRadius * kDiscRadius) return true;  // the square outside the disc
  const auto& centres = bit_centres();
  for (int i = 0; i < kBits; ++i) {
    if (!((code >> i) & 1U)) continue;
    const double eu = u - centres[static_cast<std::size_t>(i)].u, ev = v - centres[static_cast<std::size_t>(i)].v;
    if (eu * eu + ev * ev < kDotRadius * kDotRadius) return true;
  }
  return false;
}

}  // namespace platehand::geometry::marker::stag
