#pragma once
// Binary frames: one cloth's particle positions at one instant (PROTOCOL.md, "Binary frames").
//
// Layout, little-endian, 64-byte header then payload:
//   offset  size  field
//        0     4  magic "DRPF" (bytes 0x44 0x52 0x50 0x46)
//        4     2  protocol version (uint16)
//        6     2  encoding: 0 = f32, 1 = q16 (uint16)
//        8     4  frame index (uint32)
//       12     4  cloth id (uint32)
//       16     8  simulation time, s (float64)
//       24     4  vertex count n (uint32)
//       28     4  header size in bytes, 64 (uint32): the payload starts here
//       32    12  bounds minimum x, y, z, m (3 x float32)
//       44    12  bounds maximum x, y, z, m (3 x float32)
//       56     4  flags: bit 0 diverged, bit 1 asleep (uint32)
//       60     4  reserved, 0
//       64        payload
// f32: n x 3 float32, particle k's x, y, z at 64 + 12 k (a Float32Array over the buffer).
// q16: n x 3 uint16, q = round((x - lo) / (hi - lo) * 65535) per axis (0 where hi = lo),
//      decoded as lo + q (hi - lo) / 65535; zero-padded to a multiple of 4 bytes. On each axis
//      the decoded position is within (hi - lo) / 131070 of the simulated position, plus the
//      float32 rounding of the decoded value (2^-24 of its magnitude).
// The bounds enclose every position: lo is rounded down and hi up to float32.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drape/core/types.hpp"

namespace drape::protocol {

enum class Encoding : std::uint16_t { f32 = 0, q16 = 1 };
std::optional<Encoding> parse_encoding(const std::string& name);
const char* encoding_name(Encoding encoding);

constexpr std::uint32_t kFrameMagic = 0x46505244;  // "DRPF" read as a little-endian uint32
constexpr std::size_t kFrameHeaderBytes = 64;
constexpr std::uint32_t kFlagDiverged = 1u << 0;
constexpr std::uint32_t kFlagAsleep = 1u << 1;

struct FrameHeader {
  std::uint16_t version = 0;
  Encoding encoding = Encoding::f32;
  std::uint32_t frame = 0;
  std::uint32_t cloth = 0;
  double time = 0.0;  // s
  std::uint32_t vertex_count = 0;
  float lo[3] = {0, 0, 0};  // m
  float hi[3] = {0, 0, 0};  // m
  std::uint32_t flags = 0;
};

// Total message size of a frame of n vertices.
std::size_t frame_bytes(Encoding encoding, std::size_t n);

// Writes the frame of `positions` (n x 3, m) into out, resizing it. header.vertex_count and the
// bounds are filled in from the positions.
void encode_frame(FrameHeader header, const Field3& positions, std::string& out);

struct DecodedFrame {
  FrameHeader header;
  std::vector<float> positions;  // n x 3, interleaved x y z, m
};
// Reads a frame; on a malformed one returns nothing and says why.
std::optional<DecodedFrame> decode_frame(const void* data, std::size_t size, std::string* why = nullptr);

}  // namespace drape::protocol
