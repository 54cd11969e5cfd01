#include "io/import/ply_header.hpp"

#include <charconv>

#include "meshquery/types.hpp"

namespace mq::detail::ply {
namespace {

struct ScalarName {
  const char* name;
  Scalar type;
};
// The PLY 1.0 names, then the sized aliases many writers use.
constexpr ScalarName scalar_names[] = {
    {"char", Scalar::i8},     {"uchar", Scalar::u8},     {"short", Scalar::i16},   {"ushort", Scalar::u16},
    {"int", Scalar::i32},     {"uint", Scalar::u32},     {"float", Scalar::f32},   {"double", Scalar::f64},
    {"int8", Scalar::i8},     {"uint8", Scalar::u8},     {"int16", Scalar::i16},   {"uint16", Scalar::u16},
    {"int32", Scalar::i32},   {"uint32", Scalar::u32},   {"float32", Scalar::f32}, {"float64", Scalar::f64},
};

// The header's lines, split at '\n' (a trailing '\r' dropped), with their 1-based numbers.
class HeaderLines {
 public:
  HeaderLines(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}

  bool next(std::string_view& line) {
    if (pos_ >= bytes_.size()) return false;
    std::size_t end = bytes_.find('\n', pos_);
    const bool last = end == std::string_view::npos;
    if (last) end = bytes_.size();
    line = bytes_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = last ? end : end + 1;
    ++number_;
    return true;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(name_ + ": header line " + std::to_string(number_) + ": " + what);
  }
  std::size_t pos() const { return pos_; }
  std::size_t number() const { return number_; }

 private:
  std::string_view bytes_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

// Space/tab-separated words of one header line.
std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t b = line.find_first_not_of(" \t\f\v", pos);
    if (b == std::string_view::npos) return out;
    std::size_t e = line.find_first_of(" \t\f\v", b);
    if (e == std::string_view::npos) e = line.size();
    out.push_back(line.substr(b, e - b));
    pos = e;
  }
}

Scalar scalar_type(std::string_view word, const HeaderLines& lines) {
  for (const ScalarName& s : scalar_names)
    if (word == s.name) return s.type;
  lines.fail("unknown property type '" + std::string(word) + "'");
}

Format parse_format(const std::vector<std::string_view>& w, const HeaderLines& lines) {
  if (w.size() != 3) lines.fail("expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
  if (w[2] != "1.0") lines.fail("unsupported PLY version '" + std::string(w[2]) + "' (only 1.0)");
  if (w[1] == "ascii") return Format::ascii;
  if (w[1] == "binary_little_endian") return Format::binary_little_endian;
  if (w[1] == "binary_big_endian") return Format::binary_big_endian;
  lines.fail("unknown format '" + std::string(w[1]) + "'");
}

Property parse_property(const std::vector<std::string_view>& w, const HeaderLines& lines) {
  Property p;
  if (w.size() == 3) {
    p.type = scalar_type(w[1], lines);
    p.name = w[2];
  } else if (w.size() == 5 && w[1] == "list") {
    p.is_list = true;
    p.count_type = scalar_type(w[2], lines);
    if (!is_integer(p.count_type)) lines.fail("list count type '" + std::string(w[2]) + "' is not an integer type");
    p.type = scalar_type(w[3], lines);
    p.name = w[4];
  } else {
    lines.fail("expected 'property <type> <name>' or 'property list <count type> <item type> <name>'");
  }
  return p;
}

Element parse_element(const std::vector<std::string_view>& w, const HeaderLines& lines) {
  if (w.size() != 3) lines.fail("expected 'element <name> <count>'");
  Element e;
  e.name = w[1];
  e.header_line = lines.number();
  const auto [end, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
  if (ec != std::errc() || end != w[2].data() + w[2].size())
    lines.fail("bad count '" + std::string(w[2]) + "' of element '" + e.name + "'");
  return e;
}

}  // namespace

std::size_t scalar_bytes(Scalar t) {
  switch (t) {
    case Scalar::i8: case Scalar::u8: return 1;
    case Scalar::i16: case Scalar::u16: return 2;
    case Scalar::i32: case Scalar::u32: case Scalar::f32: return 4;
    case Scalar::f64: return 8;
  }
  return 0;
}

bool is_integer(Scalar t) { return t != Scalar::f32 && t != Scalar::f64; }

const char* scalar_name(Scalar t) {
  for (const ScalarName& s : scalar_names)
    if (s.type == t) return s.name;
  return "?";
}

int Element::find(std::string_view property_name) const {
  for (std::size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == property_name) return static_cast<int>(i);
  return -1;
}

Header parse_header(std::string_view bytes, const std::string& name) {
  HeaderLines lines(bytes, name);
  std::string_view line;
  if (!lines.next(line) || line != "ply") throw Error(name + ": not a PLY file (the first line is not 'ply')");
  Header h;
  bool have_format = false;
  while (true) {
    if (!lines.next(line)) throw Error(name + ": the PLY header has no 'end_header' line");
    const std::vector<std::string_view> w = words(line);
    if (w.empty()) continue;
    const std::string_view keyword = w[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      if (w.size() != 1) lines.fail("unexpected words after 'end_header'");
      break;
    }
    if (keyword == "format") {
      if (have_format) lines.fail("a second 'format' line");
      h.format = parse_format(w, lines);
      have_format = true;
    } else if (keyword == "element") {
      if (!have_format) lines.fail("'element' before the 'format' line");
      h.elements.push_back(parse_element(w, lines));
    } else if (keyword == "property") {
      if (h.elements.empty()) lines.fail("'property' before any 'element'");
      Property p = parse_property(w, lines);
      if (h.elements.back().find(p.name) >= 0)
        lines.fail("duplicate property '" + p.name + "' in element '" + h.elements.back().name + "'");
      h.elements.back().properties.push_back(std::move(p));
    } else {
      lines.fail("unknown header keyword '" + std::string(keyword.substr(0, 40)) + "'");
    }
  }
  if (!have_format) throw Error(name + ": the PLY header has no 'format' line");
  h.data_offset = lines.pos();
  h.data_line = lines.number() + 1;
  return h;
}

}  // namespace mq::detail::ply
