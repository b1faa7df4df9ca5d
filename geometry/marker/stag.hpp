#pragma once
// STag markers (Benligiray, Topal and Akinlar, "STag: A Stable Fiducial Marker System",
// Image and Vision Computing 2019): the libraries' codebooks and the marker's geometry,
// written from the paper and the published numbers (geometry/marker/stag/README.md). Pure
// data and arithmetic, no OpenCV: the detector reads with it, the simulated camera draws
// with it. Non-RT (the codebooks are parsed on first use).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace platehand::geometry::marker::stag {

// Lengths are fractions of the black square's side S, in the square's own frame: u to
// the right, v down, (0, 0) its top-left corner and (1, 1) its bottom-right.
inline constexpr int kBits = 48;
inline constexpr int kBitsPerQuarter = 12;   // a quarter turn shifts the code by 12 bits
inline constexpr double kQuietZone = 0.125;  // white margin printed around the square
inline constexpr double kDiscRadius = 0.4;   // white disc, centred
inline constexpr double kCodeRadius = 0.35;  // the code's circle; plain white out to the disc's edge
inline constexpr double kDotRadius = 0.0625 * 2 * kCodeRadius;  // a 1 bit's black dot

using Codeword = std::uint64_t;  // bit i is character i of the codebook's line

// "stag_hd21" -> 21; 0 for a name that is no STag library.
int library_distance(const std::string& dictionary_name) noexcept;
inline bool is_stag(const std::string& dictionary_name) noexcept { return library_distance(dictionary_name) != 0; }

// The code as read after the marker turned `quarters` quarter turns (counter-clockwise as
// seen): bit i moves to i + 12 * quarters (mod 48).
Codeword rotate(Codeword code, int quarters) noexcept;
int hamming(Codeword a, Codeword b) noexcept;

struct Match {
  int id = -1;
  int quarters = 0;  // the read code is the codeword rotated this many quarters
  int distance = 0;  // bits corrected
};

class Codebook {
 public:
  // Parses the embedded library HD`distance` (11, 13, ... 23). Throws std::invalid_argument.
  explicit Codebook(int distance);
  int distance() const noexcept { return distance_; }
  int correction_radius() const noexcept { return (distance_ - 1) / 2; }
  int size() const noexcept { return static_cast<int>(codes_.size()); }
  Codeword code(int id) const { return codes_.at(static_cast<std::size_t>(id)); }
  // The nearest codeword, in any of its four rotations, within the correction radius of
  // `read`; none when two are equally near (the distance holds between the listed
  // codewords, not across their rotations).
  std::optional<Match> match(Codeword read) const noexcept;

 private:
  int distance_;
  std::vector<Codeword> codes_;
  std::vector<Codeword> rotated_;  // codes_ in rotations 0..3, interleaved: 4 id + q
};

// The library for a dictionary name ("stag_hd21"), parsed once and shared. Throws
// std::invalid_argument for a name that is no STag library.
const Codebook& codebook(const std::string& dictionary_name);

struct SquarePoint {
  double u = 0.0, v = 0.0;
};
// Where bit i's dot is centred.
const std::array<SquarePoint, kBits>& bit_centres() noexcept;
// Sample points a reader knows: black in the square's corners (outside the disc), white
// in the ring between the code and the disc's edge. Twelve of each.
const std::array<SquarePoint, 12>& known_black() noexcept;
const std::array<SquarePoint, 12>& known_white() noexcept;

// The printed marker at (u, v): true where it is black. Outside the square (the quiet
// zone) is white.
bool is_black(Codeword code, double u, double v) noexcept;

}  // namespace platehand::geometry::marker::stag
