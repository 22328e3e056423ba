#include <kinect_mapping/image_io.h>

#include <png.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>

namespace kinect_mapping
{
namespace
{
[[noreturn]] void fail(const std::string& path, const std::string& what)
{
  throw std::runtime_error(path + ": " + what);
}

struct FileCloser
{
  void operator()(FILE* file) const
  {
    if (file)
      std::fclose(file);
  }
};
using FilePtr = std::unique_ptr<FILE, FileCloser>;

FilePtr openFile(const std::string& path, const char* mode)
{
  FilePtr file(std::fopen(path.c_str(), mode));
  if (!file)
    fail(path, std::string(mode[0] == 'r' ? "cannot open for reading: " : "cannot open for writing: ") +
                   std::strerror(errno));
  return file;
}

std::string describePngType(int bit_depth, int color_type)
{
  std::string name;
  switch (color_type)
  {
    case PNG_COLOR_TYPE_GRAY: name = "grayscale"; break;
    case PNG_COLOR_TYPE_GRAY_ALPHA: name = "grayscale+alpha"; break;
    case PNG_COLOR_TYPE_RGB: name = "RGB"; break;
    case PNG_COLOR_TYPE_RGB_ALPHA: name = "RGBA"; break;
    case PNG_COLOR_TYPE_PALETTE: name = "palette"; break;
    default: name = "unknown color type"; break;
  }
  return std::to_string(bit_depth) + "-bit " + name;
}

// libpng reports errors by longjmp. Everything a longjmp may leave behind lives in this struct,
// which the caller owns, so no C++ object with a destructor is skipped by the jump.
struct PngState
{
  png_structp png = nullptr;
  png_infop info = nullptr;
  char message[256] = {0};
  std::vector<uint8_t> pixels;
  std::vector<png_bytep> rows;
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int bit_depth = 0;
  int color_type = 0;
  int channels = 0;
  size_t row_bytes = 0;
};

void pngError(png_structp png, png_const_charp message)
{
  auto* state = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof(state->message), "%s", message);
  png_longjmp(png, 1);
}

void pngWarning(png_structp, png_const_charp)
{
  // Warnings (e.g. an unknown chunk or an sRGB profile quirk) do not affect the pixels.
}

enum class ReadMode
{
  kGray16,
  kGray8,
  kRgb8
};

// Returns false with state->message set when libpng failed.
bool readPngInto(FILE* file, ReadMode mode, PngState* state)
{
  if (setjmp(png_jmpbuf(state->png)))
    return false;
  png_init_io(state->png, file);
  png_read_info(state->png, state->info);
  state->width = png_get_image_width(state->png, state->info);
  state->height = png_get_image_height(state->png, state->info);
  state->bit_depth = png_get_bit_depth(state->png, state->info);
  state->color_type = png_get_color_type(state->png, state->info);

  if (mode == ReadMode::kGray16)
  {
    if (state->bit_depth != 16 || state->color_type != PNG_COLOR_TYPE_GRAY)
    {
      std::snprintf(state->message, sizeof(state->message), "expected a 16-bit grayscale PNG, found %s",
                    describePngType(state->bit_depth, state->color_type).c_str());
      return false;
    }
    const uint16_t probe = 1;
    if (*reinterpret_cast<const uint8_t*>(&probe) == 1)
      png_set_swap(state->png);
  }
  else
  {
    if (state->color_type == PNG_COLOR_TYPE_PALETTE)
      png_set_palette_to_rgb(state->png);
    if (state->color_type == PNG_COLOR_TYPE_GRAY && state->bit_depth < 8)
      png_set_expand_gray_1_2_4_to_8(state->png);
    if (state->bit_depth == 16)
      png_set_strip_16(state->png);
    if (state->color_type & PNG_COLOR_MASK_ALPHA)
      png_set_strip_alpha(state->png);
    // A palette with transparency would otherwise gain an alpha channel on expansion.
    if (png_get_valid(state->png, state->info, PNG_INFO_tRNS))
      png_set_strip_alpha(state->png);
    const bool source_is_color = (state->color_type & PNG_COLOR_MASK_COLOR) != 0;
    if (mode == ReadMode::kRgb8 && !source_is_color)
      png_set_gray_to_rgb(state->png);
    if (mode == ReadMode::kGray8 && source_is_color)
      png_set_rgb_to_gray_fixed(state->png, 1, -1, -1);
  }
  png_read_update_info(state->png, state->info);
  state->channels = png_get_channels(state->png, state->info);
  state->row_bytes = png_get_rowbytes(state->png, state->info);
  state->pixels.resize(state->row_bytes * state->height);
  state->rows.resize(state->height);
  for (png_uint_32 y = 0; y < state->height; ++y)
    state->rows[y] = state->pixels.data() + y * state->row_bytes;
  png_read_image(state->png, state->rows.data());
  png_read_end(state->png, nullptr);
  return true;
}

void readPngFile(const std::string& path, ReadMode mode, PngState* state)
{
  FilePtr file = openFile(path, "rb");
  uint8_t signature[8] = {0};
  if (std::fread(signature, 1, 8, file.get()) != 8 || png_sig_cmp(signature, 0, 8) != 0)
    fail(path, "not a PNG file");
  state->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, state, pngError, pngWarning);
  if (!state->png)
    fail(path, "libpng could not create a read struct");
  state->info = png_create_info_struct(state->png);
  bool ok = state->info != nullptr;
  if (ok)
  {
    png_set_sig_bytes(state->png, 8);
    ok = readPngInto(file.get(), mode, state);
  }
  png_destroy_read_struct(&state->png, state->info ? &state->info : nullptr, nullptr);
  if (!ok)
    fail(path, std::string("cannot read PNG: ") + (state->message[0] ? state->message : "out of memory"));
}

bool writePngFrom(FILE* file, const uint8_t* pixels, int width, int height, int bit_depth, int channels,
                  PngState* state)
{
  if (setjmp(png_jmpbuf(state->png)))
    return false;
  png_init_io(state->png, file);
  const int color_type = channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY;
  png_set_IHDR(state->png, state->info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // Depth images compress well and are written rarely; speed matters more than the last percent.
  png_set_compression_level(state->png, 3);
  png_write_info(state->png, state->info);
  if (bit_depth == 16)
  {
    const uint16_t probe = 1;
    if (*reinterpret_cast<const uint8_t*>(&probe) == 1)
      png_set_swap(state->png);
  }
  const size_t row_bytes = static_cast<size_t>(width) * channels * (bit_depth / 8);
  for (int y = 0; y < height; ++y)
    png_write_row(state->png, const_cast<png_bytep>(pixels + y * row_bytes));
  png_write_end(state->png, nullptr);
  return true;
}

void writePngFile(const std::string& path, const uint8_t* pixels, int width, int height, int bit_depth,
                  int channels)
{
  if (width <= 0 || height <= 0)
    fail(path, "cannot write an empty image");
  if (channels != 1 && channels != 3)
    fail(path, "PNG writer supports 1 or 3 channels, got " + std::to_string(channels));
  FilePtr file = openFile(path, "wb");
  PngState state;
  state.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, pngError, pngWarning);
  if (!state.png)
    fail(path, "libpng could not create a write struct");
  state.info = png_create_info_struct(state.png);
  bool ok = state.info != nullptr && writePngFrom(file.get(), pixels, width, height, bit_depth, channels, &state);
  png_destroy_write_struct(&state.png, state.info ? &state.info : nullptr);
  if (ok && std::fflush(file.get()) != 0)
    fail(path, std::string("write failed: ") + std::strerror(errno));
  if (!ok)
    fail(path, std::string("cannot write PNG: ") + (state.message[0] ? state.message : "out of memory"));
}

void checkImage(const std::string& path, int width, int height, int channels, size_t size)
{
  if (width <= 0 || height <= 0)
    fail(path, "cannot write an empty image");
  if (size != static_cast<size_t>(width) * height * channels)
    fail(path, "image data size does not match width x height x channels");
}

// Reads one whitespace-separated header token of a PNM file, skipping '#' comments.
bool readPnmToken(std::istream& in, std::string* token)
{
  token->clear();
  int c;
  while ((c = in.get()) != EOF)
  {
    if (c == '#')
    {
      while ((c = in.get()) != EOF && c != '\n')
        ;
      continue;
    }
    if (!std::isspace(c))
      break;
  }
  if (c == EOF)
    return false;
  do
  {
    token->push_back(static_cast<char>(c));
    c = in.get();
  } while (c != EOF && !std::isspace(c));
  // Exactly one whitespace byte separates the header from the raster; it was consumed above.
  return true;
}

long parsePnmNumber(const std::string& path, const std::string& token, const char* what)
{
  char* end = nullptr;
  const long value = std::strtol(token.c_str(), &end, 10);
  if (token.empty() || *end != '\0' || value <= 0)
    fail(path, std::string("bad PGM header: ") + what + " '" + token + "'");
  return value;
}
}  // namespace

Image16 readPng16(const std::string& path)
{
  PngState state;
  readPngFile(path, ReadMode::kGray16, &state);
  Image16 image(static_cast<int>(state.width), static_cast<int>(state.height), 1);
  std::memcpy(image.data.data(), state.pixels.data(), image.data.size() * sizeof(uint16_t));
  return image;
}

Image8 readPng8(const std::string& path, int channels)
{
  if (channels != 1 && channels != 3)
    fail(path, "readPng8 supports 1 or 3 channels, got " + std::to_string(channels));
  PngState state;
  readPngFile(path, channels == 3 ? ReadMode::kRgb8 : ReadMode::kGray8, &state);
  if (state.channels != channels)
    fail(path, "unexpected channel count " + std::to_string(state.channels) + " after conversion");
  Image8 image(static_cast<int>(state.width), static_cast<int>(state.height), channels);
  std::memcpy(image.data.data(), state.pixels.data(), image.data.size());
  return image;
}

void writePng(const std::string& path, const Image16& image)
{
  if (image.channels != 1)
    fail(path, "16-bit PNG writer supports 1 channel, got " + std::to_string(image.channels));
  checkImage(path, image.width, image.height, image.channels, image.data.size());
  writePngFile(path, reinterpret_cast<const uint8_t*>(image.data.data()), image.width, image.height, 16, 1);
}

void writePng(const std::string& path, const Image8& image)
{
  checkImage(path, image.width, image.height, image.channels, image.data.size());
  writePngFile(path, image.data.data(), image.width, image.height, 8, image.channels);
}

Image16 readPgm16(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    fail(path, std::string("cannot open for reading: ") + std::strerror(errno));
  std::string magic, width_token, height_token, maxval_token;
  if (!readPnmToken(in, &magic) || magic != "P5")
    fail(path, "not a binary PGM (P5) file");
  if (!readPnmToken(in, &width_token) || !readPnmToken(in, &height_token) || !readPnmToken(in, &maxval_token))
    fail(path, "truncated PGM header");
  const long width = parsePnmNumber(path, width_token, "width");
  const long height = parsePnmNumber(path, height_token, "height");
  const long maxval = parsePnmNumber(path, maxval_token, "maxval");
  if (maxval > 65535 || width > 1 << 16 || height > 1 << 16)
    fail(path, "bad PGM header: size or maxval out of range");

  Image16 image(static_cast<int>(width), static_cast<int>(height), 1);
  const size_t bytes_per_sample = maxval > 255 ? 2 : 1;
  std::vector<uint8_t> raster(image.data.size() * bytes_per_sample);
  in.read(reinterpret_cast<char*>(raster.data()), static_cast<std::streamsize>(raster.size()));
  if (static_cast<size_t>(in.gcount()) != raster.size())
    fail(path, "truncated PGM raster: expected " + std::to_string(raster.size()) + " bytes, got " +
                   std::to_string(in.gcount()));
  for (size_t i = 0; i < image.data.size(); ++i)
    image.data[i] = bytes_per_sample == 2 ? static_cast<uint16_t>((raster[2 * i] << 8) | raster[2 * i + 1])
                                          : raster[i];
  return image;
}

void writePgm16(const std::string& path, const Image16& image)
{
  if (image.channels != 1)
    fail(path, "PGM writer supports 1 channel, got " + std::to_string(image.channels));
  checkImage(path, image.width, image.height, 1, image.data.size());
  std::ofstream out(path, std::ios::binary);
  if (!out)
    fail(path, std::string("cannot open for writing: ") + std::strerror(errno));
  out << "P5\n" << image.width << ' ' << image.height << "\n65535\n";
  std::vector<uint8_t> raster(image.data.size() * 2);
  for (size_t i = 0; i < image.data.size(); ++i)
  {
    raster[2 * i] = static_cast<uint8_t>(image.data[i] >> 8);
    raster[2 * i + 1] = static_cast<uint8_t>(image.data[i] & 0xff);
  }
  out.write(reinterpret_cast<const char*>(raster.data()), static_cast<std::streamsize>(raster.size()));
  out.flush();
  if (!out)
    fail(path, "write failed");
}

Image16 readDepthImage(const std::string& path)
{
  char magic[2] = {0, 0};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in)
      fail(path, std::string("cannot open for reading: ") + std::strerror(errno));
    in.read(magic, 2);
  }
  if (magic[0] == 'P' && magic[1] == '5')
    return readPgm16(path);
  if (static_cast<uint8_t>(magic[0]) == 0x89 && magic[1] == 'P')
    return readPng16(path);
  fail(path, "not a 16-bit depth image (expected PNG or binary PGM)");
}

// ---------------------------------------------------------------------------------------------
// Canvas

namespace
{
// Classic 5x7 font, ASCII 32..126: 5 columns per glyph, bit 0 is the top row, bit 7 the
// descender row below the baseline (g, j, p, q, y).
const uint8_t kFont5x7[95][5] = {
  {0x00, 0x00, 0x00, 0x00, 0x00}, {0x00, 0x00, 0x5F, 0x00, 0x00}, {0x00, 0x07, 0x00, 0x07, 0x00},
  {0x14, 0x7F, 0x14, 0x7F, 0x14}, {0x24, 0x2A, 0x7F, 0x2A, 0x12}, {0x23, 0x13, 0x08, 0x64, 0x62},
  {0x36, 0x49, 0x55, 0x22, 0x50}, {0x00, 0x05, 0x03, 0x00, 0x00}, {0x00, 0x1C, 0x22, 0x41, 0x00},
  {0x00, 0x41, 0x22, 0x1C, 0x00}, {0x14, 0x08, 0x3E, 0x08, 0x14}, {0x08, 0x08, 0x3E, 0x08, 0x08},
  {0x00, 0x50, 0x30, 0x00, 0x00}, {0x08, 0x08, 0x08, 0x08, 0x08}, {0x00, 0x60, 0x60, 0x00, 0x00},
  {0x20, 0x10, 0x08, 0x04, 0x02}, {0x3E, 0x51, 0x49, 0x45, 0x3E}, {0x00, 0x42, 0x7F, 0x40, 0x00},
  {0x42, 0x61, 0x51, 0x49, 0x46}, {0x21, 0x41, 0x45, 0x4B, 0x31}, {0x18, 0x14, 0x12, 0x7F, 0x10},
  {0x27, 0x45, 0x45, 0x45, 0x39}, {0x3C, 0x4A, 0x49, 0x49, 0x30}, {0x01, 0x71, 0x09, 0x05, 0x03},
  {0x36, 0x49, 0x49, 0x49, 0x36}, {0x06, 0x49, 0x49, 0x29, 0x1E}, {0x00, 0x36, 0x36, 0x00, 0x00},
  {0x00, 0x56, 0x36, 0x00, 0x00}, {0x08, 0x14, 0x22, 0x41, 0x00}, {0x14, 0x14, 0x14, 0x14, 0x14},
  {0x00, 0x41, 0x22, 0x14, 0x08}, {0x02, 0x01, 0x51, 0x09, 0x06}, {0x32, 0x49, 0x79, 0x41, 0x3E},
  {0x7E, 0x11, 0x11, 0x11, 0x7E}, {0x7F, 0x49, 0x49, 0x49, 0x36}, {0x3E, 0x41, 0x41, 0x41, 0x22},
  {0x7F, 0x41, 0x41, 0x22, 0x1C}, {0x7F, 0x49, 0x49, 0x49, 0x41}, {0x7F, 0x09, 0x09, 0x09, 0x01},
  {0x3E, 0x41, 0x49, 0x49, 0x7A}, {0x7F, 0x08, 0x08, 0x08, 0x7F}, {0x00, 0x41, 0x7F, 0x41, 0x00},
  {0x20, 0x40, 0x41, 0x3F, 0x01}, {0x7F, 0x08, 0x14, 0x22, 0x41}, {0x7F, 0x40, 0x40, 0x40, 0x40},
  {0x7F, 0x02, 0x0C, 0x02, 0x7F}, {0x7F, 0x04, 0x08, 0x10, 0x7F}, {0x3E, 0x41, 0x41, 0x41, 0x3E},
  {0x7F, 0x09, 0x09, 0x09, 0x06}, {0x3E, 0x41, 0x51, 0x21, 0x5E}, {0x7F, 0x09, 0x19, 0x29, 0x46},
  {0x46, 0x49, 0x49, 0x49, 0x31}, {0x01, 0x01, 0x7F, 0x01, 0x01}, {0x3F, 0x40, 0x40, 0x40, 0x3F},
  {0x1F, 0x20, 0x40, 0x20, 0x1F}, {0x3F, 0x40, 0x38, 0x40, 0x3F}, {0x63, 0x14, 0x08, 0x14, 0x63},
  {0x07, 0x08, 0x70, 0x08, 0x07}, {0x61, 0x51, 0x49, 0x45, 0x43}, {0x00, 0x7F, 0x41, 0x41, 0x00},
  {0x02, 0x04, 0x08, 0x10, 0x20}, {0x00, 0x41, 0x41, 0x7F, 0x00}, {0x04, 0x02, 0x01, 0x02, 0x04},
  {0x40, 0x40, 0x40, 0x40, 0x40}, {0x00, 0x01, 0x02, 0x04, 0x00}, {0x20, 0x54, 0x54, 0x54, 0x78},
  {0x7F, 0x48, 0x44, 0x44, 0x38}, {0x38, 0x44, 0x44, 0x44, 0x20}, {0x38, 0x44, 0x44, 0x48, 0x7F},
  {0x38, 0x54, 0x54, 0x54, 0x18}, {0x08, 0x7E, 0x09, 0x01, 0x02}, {0x18, 0xA4, 0xA4, 0xA4, 0x7C},
  {0x7F, 0x08, 0x04, 0x04, 0x78}, {0x00, 0x44, 0x7D, 0x40, 0x00}, {0x40, 0x80, 0x84, 0x7D, 0x00},
  {0x7F, 0x10, 0x28, 0x44, 0x00}, {0x00, 0x41, 0x7F, 0x40, 0x00}, {0x7C, 0x04, 0x18, 0x04, 0x78},
  {0x7C, 0x08, 0x04, 0x04, 0x78}, {0x38, 0x44, 0x44, 0x44, 0x38}, {0xFC, 0x24, 0x24, 0x24, 0x18},
  {0x18, 0x24, 0x24, 0x18, 0xFC}, {0x7C, 0x08, 0x04, 0x04, 0x08}, {0x48, 0x54, 0x54, 0x54, 0x20},
  {0x04, 0x3F, 0x44, 0x40, 0x20}, {0x3C, 0x40, 0x40, 0x20, 0x7C}, {0x1C, 0x20, 0x40, 0x20, 0x1C},
  {0x3C, 0x40, 0x30, 0x40, 0x3C}, {0x44, 0x28, 0x10, 0x28, 0x44}, {0x1C, 0xA0, 0xA0, 0xA0, 0x7C},
  {0x44, 0x64, 0x54, 0x4C, 0x44}, {0x00, 0x08, 0x36, 0x41, 0x00}, {0x00, 0x00, 0x7F, 0x00, 0x00},
  {0x00, 0x41, 0x36, 0x08, 0x00}, {0x08, 0x04, 0x08, 0x10, 0x08},
};
constexpr int kGlyphAdvance = 6;
}  // namespace

Canvas::Canvas(int width, int height, Rgb background) : image_(std::max(width, 1), std::max(height, 1), 3)
{
  for (size_t i = 0; i < image_.data.size(); i += 3)
  {
    image_.data[i] = background.r;
    image_.data[i + 1] = background.g;
    image_.data[i + 2] = background.b;
  }
}

void Canvas::setPixel(int x, int y, Rgb color)
{
  if (x < 0 || y < 0 || x >= image_.width || y >= image_.height)
    return;
  uint8_t* pixel = &image_.at(x, y);
  pixel[0] = color.r;
  pixel[1] = color.g;
  pixel[2] = color.b;
}

void Canvas::point(int x, int y, Rgb color, int radius)
{
  fillRect(x - radius, y - radius, x + radius, y + radius, color);
}

void Canvas::line(int x0, int y0, int x1, int y1, Rgb color, int thickness)
{
  const int radius = std::max(thickness, 1) / 2;
  const int dx = std::abs(x1 - x0), sx = x0 < x1 ? 1 : -1;
  const int dy = -std::abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
  // Lines from wild coordinates (a diverged trajectory) are clipped by bounding the step count.
  const long steps = static_cast<long>(dx) - dy;
  if (steps > 4L * (image_.width + image_.height) + 16)
  {
    const int mid_x = x0 + (x1 - x0) / 2, mid_y = y0 + (y1 - y0) / 2;
    if ((mid_x != x0 || mid_y != y0) && (mid_x != x1 || mid_y != y1))
    {
      line(x0, y0, mid_x, mid_y, color, thickness);
      line(mid_x, mid_y, x1, y1, color, thickness);
      return;
    }
  }
  const bool both_outside_same_side = (x0 < -radius && x1 < -radius) || (y0 < -radius && y1 < -radius) ||
                                      (x0 >= image_.width + radius && x1 >= image_.width + radius) ||
                                      (y0 >= image_.height + radius && y1 >= image_.height + radius);
  if (both_outside_same_side)
    return;
  int error = dx + dy;
  while (true)
  {
    if (radius == 0)
      setPixel(x0, y0, color);
    else
      point(x0, y0, color, radius);
    if (x0 == x1 && y0 == y1)
      break;
    const int e2 = 2 * error;
    if (e2 >= dy)
    {
      error += dy;
      x0 += sx;
    }
    if (e2 <= dx)
    {
      error += dx;
      y0 += sy;
    }
  }
}

void Canvas::fillRect(int x0, int y0, int x1, int y1, Rgb color)
{
  const int left = std::max(std::min(x0, x1), 0), right = std::min(std::max(x0, x1), image_.width - 1);
  const int top = std::max(std::min(y0, y1), 0), bottom = std::min(std::max(y0, y1), image_.height - 1);
  for (int y = top; y <= bottom; ++y)
    for (int x = left; x <= right; ++x)
      setPixel(x, y, color);
}

void Canvas::rectOutline(int x0, int y0, int x1, int y1, Rgb color)
{
  line(x0, y0, x1, y0, color);
  line(x1, y0, x1, y1, color);
  line(x1, y1, x0, y1, color);
  line(x0, y1, x0, y0, color);
}

int Canvas::text(int x, int y, const std::string& text, Rgb color, int scale)
{
  scale = std::max(scale, 1);
  for (const char c : text)
  {
    const int index = static_cast<unsigned char>(c) - 32;
    const uint8_t* glyph = kFont5x7[(index >= 0 && index < 95) ? index : '?' - 32];
    for (int column = 0; column < 5; ++column)
      for (int row = 0; row < 8; ++row)
        if (glyph[column] & (1 << row))
          fillRect(x + column * scale, y + row * scale, x + (column + 1) * scale - 1, y + (row + 1) * scale - 1,
                   color);
    x += kGlyphAdvance * scale;
  }
  return x;
}

int Canvas::textWidth(const std::string& text, int scale)
{
  if (text.empty())
    return 0;
  return static_cast<int>(text.size()) * kGlyphAdvance * std::max(scale, 1) - std::max(scale, 1);
}

void Canvas::writePng(const std::string& path) const { kinect_mapping::writePng(path, image_); }
}  // namespace kinect_mapping
