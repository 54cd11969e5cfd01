#include "io/import/ply_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "io/import/imported_mesh.hpp"
#include "io/import/ply_header.hpp"

namespace mq::detail {
namespace {

using ply::Element;
using ply::Property;
using ply::Scalar;

// Where the reader is, for messages: "element 'face' row 12, property 'vertex_indices'" (rows count from 0).
struct Position {
  const Element* element = nullptr;
  bool in_row = false;
  std::uint64_t row = 0;
  const Property* property = nullptr;

  std::string describe() const {
    if (element == nullptr) return "";
    std::string s = "element '" + element->name + "'";
    if (in_row) s += " row " + std::to_string(row);
    if (property != nullptr) s += ", property '" + property->name + "'";
    return s + ": ";
  }
};

// Inclusive value range of an integer type.
void integer_range(Scalar t, std::int64_t& lo, std::int64_t& hi) {
  switch (t) {
    case Scalar::i8: lo = -128, hi = 127; return;
    case Scalar::u8: lo = 0, hi = 255; return;
    case Scalar::i16: lo = -32768, hi = 32767; return;
    case Scalar::u16: lo = 0, hi = 65535; return;
    case Scalar::i32: lo = -2147483648ll, hi = 2147483647ll; return;
    default: lo = 0, hi = 4294967295ll; return;  // u32
  }
}

// A double as the nearest float, saturating to +-inf beyond the float range (a plain cast would be UB there).
float to_float(double d) {
  constexpr double max = std::numeric_limits<float>::max();
  if (d > max) return std::numeric_limits<float>::infinity();
  if (d < -max) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(d);
}

// ASCII data: whitespace-separated tokens (rows may span or share lines, as in rply and most readers).
class AsciiData {
 public:
  AsciiData(std::string_view bytes, const ply::Header& h, const std::string& name, const Position& where)
      : p_(bytes.data() + h.data_offset), end_(bytes.data() + bytes.size()), line_(h.data_line), name_(name),
        where_(where) {}

  /// Upper bound of the rows left: every value takes a character and a separator.
  std::uint64_t row_bound(std::uint64_t values_per_row) const {
    return (static_cast<std::uint64_t>(end_ - p_) + 1) / (2 * values_per_row);
  }
  std::int64_t integer(Scalar t) {
    const std::string_view tok = token();
    std::int64_t v = 0;
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || end != tok.data() + tok.size())
      fail("bad " + std::string(ply::scalar_name(t)) + " value '" + std::string(tok.substr(0, 40)) + "'");
    std::int64_t lo = 0, hi = 0;
    integer_range(t, lo, hi);
    if (v < lo || v > hi) fail("value " + std::to_string(v) + " out of range for type " + ply::scalar_name(t));
    return v;
  }
  /// A coordinate: float values parsed as float (correctly rounded), others as double then saturated to float.
  float coordinate(Scalar t) {
    if (ply::is_integer(t)) return static_cast<float>(integer(t));
    const std::string_view tok = token();
    const char* const first = tok.data();
    const char* const last = first + tok.size();
    if (t == Scalar::f32) {
      float f = 0;
      const auto [end, ec] = std::from_chars(first, last, f);
      if (ec == std::errc() && end == last) return f;
    }
    double v = 0;  // a double, or a float value beyond the float range (then +-inf, or 0 when tiny)
    const auto [end, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || end != last)
      fail("bad " + std::string(ply::scalar_name(t)) + " value '" + std::string(tok.substr(0, 40)) + "'");
    return to_float(v);
  }
  void skip(Scalar) { token(); }
  void skip_items(std::uint64_t n, Scalar) {
    for (std::uint64_t i = 0; i < n; ++i) token();  // each consumes input or fails at the end: bounded
  }
  /// Fails unless `n` list items could still follow.
  void require_items(std::uint64_t n, Scalar) const {
    if (n > row_bound(1)) fail("list of " + std::to_string(n) + " items longer than the rest of the file");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(name_ + ": line " + std::to_string(line_) + ": " + where_.describe() + what);
  }

 private:
  static bool space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  std::string_view token() {
    while (p_ < end_ && space(*p_)) line_ += *p_++ == '\n';
    if (p_ == end_) fail("unexpected end of file");
    const char* begin = p_;
    while (p_ < end_ && !space(*p_)) ++p_;
    return {begin, static_cast<std::size_t>(p_ - begin)};
  }

  const char* p_;
  const char* end_;
  std::size_t line_;
  const std::string& name_;
  const Position& where_;
};

// Binary data in either byte order.
class BinaryData {
 public:
  BinaryData(std::string_view bytes, const ply::Header& h, const std::string& name, const Position& where)
      : begin_(reinterpret_cast<const unsigned char*>(bytes.data())), p_(begin_ + h.data_offset),
        end_(begin_ + bytes.size()), swap_(h.format == ply::Format::binary_big_endian), name_(name), where_(where) {}

  std::uint64_t row_bound(std::uint64_t row_bytes) const { return remaining() / row_bytes; }
  std::int64_t integer(Scalar t) {
    switch (t) {
      case Scalar::i8: return load<std::int8_t>();
      case Scalar::u8: return load<std::uint8_t>();
      case Scalar::i16: return load<std::int16_t>();
      case Scalar::u16: return load<std::uint16_t>();
      case Scalar::i32: return load<std::int32_t>();
      case Scalar::u32: return load<std::uint32_t>();
      default: fail("expected an integer type");  // ruled out by the callers
    }
  }
  float coordinate(Scalar t) {
    if (t == Scalar::f32) return load<float>();
    if (t == Scalar::f64) return to_float(load<double>());
    return static_cast<float>(integer(t));
  }
  void skip(Scalar t) {
    need(ply::scalar_bytes(t));
    p_ += ply::scalar_bytes(t);
  }
  void skip_items(std::uint64_t n, Scalar t) {
    require_items(n, t);
    p_ += n * ply::scalar_bytes(t);
  }
  /// Fails unless `n` list items of type `t` still follow.
  void require_items(std::uint64_t n, Scalar t) const {
    if (n > remaining() / ply::scalar_bytes(t))
      fail("list of " + std::to_string(n) + " items longer than the rest of the file");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(name_ + ": byte " + std::to_string(p_ - begin_) + ": " + where_.describe() + what);
  }

 private:
  std::uint64_t remaining() const { return static_cast<std::uint64_t>(end_ - p_); }
  void need(std::size_t n) const {
    if (remaining() < n) fail("unexpected end of file");
  }
  template <class T>
  T load() {
    need(sizeof(T));
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, p_, sizeof(T));
    if (swap_)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
    p_ += sizeof(T);
    T v;
    std::memcpy(&v, raw, sizeof(T));
    return v;
  }

  const unsigned char* begin_;
  const unsigned char* p_;
  const unsigned char* end_;
  bool swap_;
  const std::string& name_;
  const Position& where_;
};

// What the mesh needs from the header: which element holds what, checked once before any data is read.
struct Layout {
  const Element* vertex = nullptr;
  int xyz[3] = {-1, -1, -1};
  const Element* face = nullptr;
  int corners = -1;  // the vertex index list in `face`
};

Layout find_layout(const ply::Header& h, const std::string& name) {
  auto fail = [&](const Element& e, const std::string& what) -> void {
    throw Error(name + ": header line " + std::to_string(e.header_line) + ": element '" + e.name + "': " + what);
  };
  Layout l;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") {
      if (l.vertex != nullptr) fail(e, "a second 'vertex' element");
      l.vertex = &e;
      for (int a = 0; a < 3; ++a) {
        const char* axis[3] = {"x", "y", "z"};
        l.xyz[a] = e.find(axis[a]);
        if (l.xyz[a] < 0) fail(e, std::string("no '") + axis[a] + "' property");
        if (e.properties[l.xyz[a]].is_list) fail(e, std::string("'") + axis[a] + "' is a list, not a number");
      }
      if (e.count > 0xFFFFFFFFull) fail(e, "more than 2^32-1 vertices");
    } else if (e.name == "face") {
      if (l.face != nullptr) fail(e, "a second 'face' element");
      l.face = &e;
      l.corners = e.find("vertex_indices");
      if (l.corners < 0) l.corners = e.find("vertex_index");
      if (l.corners < 0) fail(e, "no 'vertex_indices' (or 'vertex_index') list");
      const Property& p = e.properties[l.corners];
      if (!p.is_list || !ply::is_integer(p.type))
        fail(e, "'" + p.name + "' is not a list of integers");
    }
  }
  if (l.vertex == nullptr) throw Error(name + ": the PLY file has no 'vertex' element");
  if (l.face == nullptr) throw Error(name + ": the PLY file has no 'face' element (no triangles)");
  return l;
}

// The least input one row of `e` takes: binary, its scalars and list counts in bytes; ascii, its value count
// (AsciiData::row_bound turns that into bytes).
template <class Data>
std::uint64_t value_measure(Scalar t) {
  return std::is_same_v<Data, BinaryData> ? ply::scalar_bytes(t) : 1;
}
template <class Data>
std::uint64_t row_measure(const Element& e) {
  std::uint64_t m = 0;
  for (const Property& p : e.properties) m += value_measure<Data>(p.is_list ? p.count_type : p.type);
  return m;
}

template <class Data>
class RowReader {
 public:
  RowReader(Data& data, Position& where, const Layout& layout) : data_(data), where_(where), layout_(layout) {}

  void read_element(const Element& e, std::vector<Vec3>& positions, std::vector<std::uint32_t>& indices) {
    where_ = {.element = &e};
    const std::uint64_t measure = row_measure<Data>(e);
    if (measure == 0) return;  // no properties: the rows take no input
    if (e.count > data_.row_bound(measure))
      data_.fail(std::to_string(e.count) + " rows declared, more than the rest of the file could hold");
    if (&e == layout_.vertex) positions.resize(e.count);
    if (&e == layout_.face) {
      // As many triangles as the rest of the file could hold rows of triangles, at most.
      const Property& corners = e.properties[layout_.corners];
      indices.reserve(3 * std::min(e.count, data_.row_bound(measure + 3 * value_measure<Data>(corners.type))));
    }
    where_.in_row = true;
    for (std::uint64_t r = 0; r < e.count; ++r) {
      where_.row = r;
      where_.property = nullptr;
      if (&e == layout_.vertex)
        read_vertex(e, positions[r]);
      else if (&e == layout_.face)
        read_face(e, indices);
      else
        for (const Property& p : e.properties) skip(p);
    }
    where_ = {};
  }

 private:
  void skip(const Property& p) {
    where_.property = &p;
    if (p.is_list)
      data_.skip_items(count(p), p.type);
    else
      data_.skip(p.type);
  }
  std::uint64_t count(const Property& p) {
    const std::int64_t n = data_.integer(p.count_type);
    if (n < 0) data_.fail("negative list count " + std::to_string(n));
    return static_cast<std::uint64_t>(n);
  }
  void read_vertex(const Element& e, Vec3& out) {
    float xyz[3] = {0, 0, 0};
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const Property& p = e.properties[i];
      int axis = -1;
      for (int a = 0; a < 3; ++a)
        if (static_cast<int>(i) == layout_.xyz[a]) axis = a;
      if (axis < 0) {
        skip(p);
        continue;
      }
      where_.property = &p;
      xyz[axis] = data_.coordinate(p.type);
    }
    out = {xyz[0], xyz[1], xyz[2]};
  }
  void read_face(const Element& e, std::vector<std::uint32_t>& indices) {
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const Property& p = e.properties[i];
      if (static_cast<int>(i) != layout_.corners) {
        skip(p);
        continue;
      }
      where_.property = &p;
      const std::uint64_t n = count(p);
      data_.require_items(n, p.type);
      corners_.clear();
      for (std::uint64_t k = 0; k < n; ++k) {
        const std::int64_t v = data_.integer(p.type);
        if (v < 0 || static_cast<std::uint64_t>(v) >= layout_.vertex->count)
          data_.fail("corner " + std::to_string(k) + ": vertex index " + std::to_string(v) + " out of range (" +
                     std::to_string(layout_.vertex->count) + " vertices)");
        corners_.push_back(static_cast<std::uint32_t>(v));
      }
      // Fan from the first corner: (0,1,2), (0,2,3), ...
      for (std::size_t k = 1; k + 1 < corners_.size(); ++k)
        indices.insert(indices.end(), {corners_[0], corners_[k], corners_[k + 1]});
    }
  }

  Data& data_;
  Position& where_;
  const Layout& layout_;
  std::vector<std::uint32_t> corners_;
};

template <class Data>
void read_data(Data& data, Position& where, const ply::Header& h, const Layout& layout, std::vector<Vec3>& positions,
               std::vector<std::uint32_t>& indices) {
  RowReader<Data> rows(data, where, layout);
  for (const Element& e : h.elements) rows.read_element(e, positions, indices);
}

}  // namespace

Mesh parse_ply(std::string_view bytes, const std::string& name) {
  const ply::Header header = ply::parse_header(bytes, name);
  const Layout layout = find_layout(header, name);
  std::vector<Vec3> positions;
  std::vector<std::uint32_t> indices;
  Position where;
  if (header.format == ply::Format::ascii) {
    AsciiData data(bytes, header, name, where);
    read_data(data, where, header, layout, positions, indices);
  } else {
    BinaryData data(bytes, header, name, where);
    read_data(data, where, header, layout, positions, indices);
  }
  return imported_mesh(positions, indices, name);
}

}  // namespace mq::detail
