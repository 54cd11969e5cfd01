// PNG encoding with stb_image_write (libstb-dev, used header-only), into memory, then an atomic write.
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb_image_write.h>

#include <cstddef>

#include <meshquery/io.hpp>

#include "png_writer.hpp"

namespace mqcli {

void write_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  std::vector<std::byte> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<std::byte>*>(context);
    const auto* bytes = static_cast<const std::byte*>(data);
    out->insert(out->end(), bytes, bytes + size);
  };
  if (stbi_write_png_to_func(append, &png, width, height, 3, rgb.data(), width * 3) == 0 || png.empty())
    throw mq::Error(path + ": PNG encoding failed");
  mq::write_file_atomically(path, png);
}

}  // namespace mqcli
