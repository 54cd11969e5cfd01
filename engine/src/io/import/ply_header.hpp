#pragma once
// The header of a PLY file (Greg Turk's polygon file format, as written by the Stanford 3D scanning repository and
// most tools): "ply", "format ascii|binary_little_endian|binary_big_endian 1.0", then elements with their counts and
// properties (scalars, or lists with a count type and an item type), "comment"/"obj_info" lines, "end_header".
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mq::detail::ply {

enum class Format : std::uint8_t { ascii, binary_little_endian, binary_big_endian };

/// The PLY scalar types, with both spellings accepted (char/int8, uchar/uint8, ..., float/float32, double/float64).
enum class Scalar : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

/// Bytes of one binary value of type `t`.
std::size_t scalar_bytes(Scalar t);
/// True for the integer types.
bool is_integer(Scalar t);
/// The name as written in headers ("uchar", "float", ...).
const char* scalar_name(Scalar t);

struct Property {
  std::string name;
  bool is_list = false;
  Scalar count_type = Scalar::u8;  ///< lists only: the type of the item count
  Scalar type = Scalar::f32;       ///< the scalar's type, or a list's item type
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  std::size_t header_line = 0;  ///< 1-based line of its "element" line, for messages

  /// Index of the property called `property_name`, or -1.
  int find(std::string_view property_name) const;
};

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  ///< byte offset of the first data byte (just after "end_header\n")
  std::size_t data_line = 0;    ///< 1-based line number of the first data line (ascii messages)
};

/// Parses the header at the start of `bytes`. Throws mq::Error "<name>: header line L: ..." on anything
/// malformed: no "ply" magic, a missing or unknown format, an unknown type or keyword, a property before any
/// element, a duplicate property, a missing "end_header". Counts are not checked against the file size here.
Header parse_header(std::string_view bytes, const std::string& name);

}  // namespace mq::detail::ply
