#include "io/import/off_reader.hpp"

#include <charconv>
#include <cstdint>
#include <vector>

#include "io/import/imported_mesh.hpp"

namespace mq::detail {
namespace {

class Lines {
 public:
  Lines(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  /// The next non-blank line with its comment removed; false at the end of the text.
  bool next(std::string_view& line) {
    while (pos_ < text_.size()) {
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++number_;
      if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
      if (line.find_first_not_of(" \t\r\f\v") != std::string_view::npos) return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(name_ + ": line " + std::to_string(number_) + ": " + what);
  }
  std::string_view require(const char* what) {
    std::string_view line;
    if (!next(line)) throw Error(name_ + ": unexpected end of file: expected " + what);
    return line;
  }

 private:
  std::string_view text_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

// Whitespace-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line) {}
  bool next(std::string_view& token) {
    const std::size_t b = line_.find_first_not_of(" \t\r\f\v", pos_);
    if (b == std::string_view::npos) return false;
    std::size_t e = line_.find_first_of(" \t\r\f\v", b);
    if (e == std::string_view::npos) e = line_.size();
    token = line_.substr(b, e - b);
    pos_ = e;
    return true;
  }

 private:
  std::string_view line_;
  std::size_t pos_ = 0;
};

template <class T>
T number(Tokens& tokens, Lines& lines, const char* what) {
  std::string_view tok;
  if (!tokens.next(tok)) lines.fail(std::string("missing ") + what);
  T value{};
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), value);
  if (ec != std::errc() || end != tok.data() + tok.size())
    lines.fail(std::string("bad ") + what + " '" + std::string(tok) + "'");
  return value;
}

}  // namespace

Mesh parse_off(std::string_view text, const std::string& name) {
  Lines lines(text, name);
  std::string_view line = lines.require("the OFF header");
  {
    Tokens t(line);
    std::string_view first;
    t.next(first);
    if (first.size() >= 3 && first.substr(first.size() - 3) == "OFF") {
      if (first.find('4') != std::string_view::npos || first.find('n') != std::string_view::npos)
        lines.fail("homogeneous (4OFF) and n-dimensional (nOFF) OFF files are not supported");
      std::string_view rest;
      if (t.next(rest)) {
        if (rest == "BINARY") lines.fail("binary OFF files are not supported");
        line = line.substr(line.find(rest));  // counts on the header line
      } else {
        line = lines.require("the vertex and face counts");
      }
    }
  }
  Tokens counts(line);
  const auto nv = number<std::uint64_t>(counts, lines, "vertex count");
  const auto nf = number<std::uint64_t>(counts, lines, "face count");
  if (nv > 0xFFFFFFFFull) lines.fail("more than 2^32-1 vertices");
  if (nv > text.size() || nf > text.size()) lines.fail("vertex/face counts larger than the file could hold");

  std::vector<Vec3> positions(nv);
  for (std::uint64_t i = 0; i < nv; ++i) {
    Tokens t(lines.require("a vertex line"));
    positions[i] = {number<float>(t, lines, "x coordinate"), number<float>(t, lines, "y coordinate"),
                    number<float>(t, lines, "z coordinate")};
  }
  std::vector<std::uint32_t> indices;
  std::vector<std::uint32_t> corners;
  for (std::uint64_t f = 0; f < nf; ++f) {
    Tokens t(lines.require("a face line"));
    const auto n = number<std::uint64_t>(t, lines, "face corner count");
    corners.clear();
    for (std::uint64_t k = 0; k < n; ++k) {
      const auto idx = number<std::uint64_t>(t, lines, "vertex index");
      if (idx >= nv)
        lines.fail("face " + std::to_string(f) + " corner " + std::to_string(k) + ": vertex index " +
                   std::to_string(idx) + " out of range (" + std::to_string(nv) + " vertices)");
      corners.push_back(static_cast<std::uint32_t>(idx));
    }
    for (std::size_t k = 1; k + 1 < corners.size(); ++k) indices.insert(indices.end(), {corners[0], corners[k], corners[k + 1]});
  }
  return imported_mesh(positions, indices, name);
}

}  // namespace mq::detail
