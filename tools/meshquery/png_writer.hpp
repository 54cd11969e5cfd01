#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace mqcli {

/// Writes an 8-bit RGB image (width * height * 3 bytes, rows top to bottom) as PNG, atomically. Throws mq::Error.
void write_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb);

}  // namespace mqcli
