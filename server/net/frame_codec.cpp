#include "frame_codec.hpp"

#include <cmath>
#include <cstring>

#include "protocol_schema.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "frames are written with the host's byte order");

namespace drape::protocol {
namespace {

template <typename T>
void put(char* out, std::size_t offset, T value) {
  std::memcpy(out + offset, &value, sizeof(T));
}
template <typename T>
T get(const char* in, std::size_t offset) {
  T value;
  std::memcpy(&value, in + offset, sizeof(T));
  return value;
}

float round_down(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) > x ? std::nextafter(f, -INFINITY) : f;
}
float round_up(double x) {
  float f = static_cast<float>(x);
  return static_cast<double>(f) < x ? std::nextafter(f, INFINITY) : f;
}

std::size_t payload_bytes(Encoding encoding, std::size_t n) {
  if (encoding == Encoding::f32) return 12 * n;
  return (6 * n + 3) / 4 * 4;
}

}  // namespace

std::optional<Encoding> parse_encoding(const std::string& name) {
  if (name == "f32") return Encoding::f32;
  if (name == "q16") return Encoding::q16;
  return std::nullopt;
}

const char* encoding_name(Encoding encoding) { return encoding == Encoding::f32 ? "f32" : "q16"; }

std::size_t frame_bytes(Encoding encoding, std::size_t n) { return kFrameHeaderBytes + payload_bytes(encoding, n); }

void encode_frame(FrameHeader header, const Field3& positions, std::string& out) {
  const std::size_t n = static_cast<std::size_t>(positions.rows());
  header.vertex_count = static_cast<std::uint32_t>(n);
  for (int a = 0; a < 3; ++a) {
    header.lo[a] = n > 0 ? round_down(positions.col(a).minCoeff()) : 0.0f;
    header.hi[a] = n > 0 ? round_up(positions.col(a).maxCoeff()) : 0.0f;
  }
  out.assign(frame_bytes(header.encoding, n), '\0');
  char* p = out.data();
  put<std::uint32_t>(p, 0, kFrameMagic);
  put<std::uint16_t>(p, 4, header.version);
  put<std::uint16_t>(p, 6, static_cast<std::uint16_t>(header.encoding));
  put<std::uint32_t>(p, 8, header.frame);
  put<std::uint32_t>(p, 12, header.cloth);
  put<double>(p, 16, header.time);
  put<std::uint32_t>(p, 24, header.vertex_count);
  put<std::uint32_t>(p, 28, static_cast<std::uint32_t>(kFrameHeaderBytes));
  for (int a = 0; a < 3; ++a) {
    put<float>(p, 32 + 4 * a, header.lo[a]);
    put<float>(p, 44 + 4 * a, header.hi[a]);
  }
  put<std::uint32_t>(p, 56, header.flags);

  char* payload = p + kFrameHeaderBytes;
  if (header.encoding == Encoding::f32) {
    for (std::size_t k = 0; k < n; ++k)
      for (int a = 0; a < 3; ++a)
        put<float>(payload, 12 * k + 4 * a, static_cast<float>(positions(static_cast<Eigen::Index>(k), a)));
    return;
  }
  // q16: q = round((x - lo) / (hi - lo) * 65535), lo and hi as the float32 values sent.
  for (int a = 0; a < 3; ++a) {
    const double lo = header.lo[a];
    const double span = static_cast<double>(header.hi[a]) - lo;
    const double scale = span > 0.0 ? 65535.0 / span : 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double q = std::round((positions(static_cast<Eigen::Index>(k), a) - lo) * scale);
      put<std::uint16_t>(payload, 6 * k + 2 * a, static_cast<std::uint16_t>(std::fmin(std::fmax(q, 0.0), 65535.0)));
    }
  }
}

std::optional<DecodedFrame> decode_frame(const void* data, std::size_t size, std::string* why) {
  auto fail = [why](const char* reason) -> std::optional<DecodedFrame> {
    if (why != nullptr) *why = reason;
    return std::nullopt;
  };
  const char* p = static_cast<const char*>(data);
  if (size < kFrameHeaderBytes) return fail("shorter than the 64-byte header");
  if (get<std::uint32_t>(p, 0) != kFrameMagic) return fail("bad magic");
  DecodedFrame frame;
  FrameHeader& h = frame.header;
  h.version = get<std::uint16_t>(p, 4);
  const std::uint16_t encoding = get<std::uint16_t>(p, 6);
  if (encoding > 1) return fail("unknown encoding");
  h.encoding = static_cast<Encoding>(encoding);
  h.frame = get<std::uint32_t>(p, 8);
  h.cloth = get<std::uint32_t>(p, 12);
  h.time = get<double>(p, 16);
  h.vertex_count = get<std::uint32_t>(p, 24);
  const std::uint32_t header_bytes = get<std::uint32_t>(p, 28);
  for (int a = 0; a < 3; ++a) {
    h.lo[a] = get<float>(p, 32 + 4 * a);
    h.hi[a] = get<float>(p, 44 + 4 * a);
  }
  h.flags = get<std::uint32_t>(p, 56);
  const std::size_t n = h.vertex_count;
  if (header_bytes < kFrameHeaderBytes || header_bytes % 4 != 0) return fail("bad header size");
  if (size != header_bytes + payload_bytes(h.encoding, n)) return fail("size does not match the vertex count");
  frame.positions.resize(3 * n);
  const char* payload = p + header_bytes;
  if (h.encoding == Encoding::f32) {
    std::memcpy(frame.positions.data(), payload, 12 * n);
  } else {
    // x = lo + q (hi - lo) / 65535, in double as a JavaScript client computes it.
    for (int a = 0; a < 3; ++a) {
      const double lo = h.lo[a];
      const double step = (static_cast<double>(h.hi[a]) - lo) / 65535.0;
      for (std::size_t k = 0; k < n; ++k)
        frame.positions[3 * k + a] = static_cast<float>(lo + get<std::uint16_t>(payload, 6 * k + 2 * a) * step);
    }
  }
  return frame;
}

}  // namespace drape::protocol
