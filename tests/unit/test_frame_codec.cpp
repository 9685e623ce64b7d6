// Binary frames: the layout of PROTOCOL.md, the golden fixture frames, and the q16 error bound.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "frame_codec.hpp"
#include "protocol_test_support.hpp"

namespace drape {
namespace {

using nlohmann::json;
using protocol::Encoding;

Field3 positions_of(const json& rows) {
  Field3 x(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t k = 0; k < rows.size(); ++k)
    for (int a = 0; a < 3; ++a) x(static_cast<Eigen::Index>(k), a) = rows[k][a].get<double>();
  return x;
}

protocol::FrameHeader header_of(const json& c) {
  protocol::FrameHeader h;
  h.version = protocol::kVersion;
  h.encoding = *protocol::parse_encoding(c["encoding"].get<std::string>());
  h.frame = c["frame"].get<std::uint32_t>();
  h.cloth = c["cloth"].get<std::uint32_t>();
  h.time = c["time"].get<double>();
  h.flags = c["flags"].get<std::uint32_t>();
  return h;
}

TEST(FrameCodec, EncoderWritesTheGoldenFramesByteForByte) {
  const json cases = test::read_json("fixtures/frames/frames.json");
  ASSERT_EQ(cases.size(), 4u);
  for (const json& c : cases) {
    std::string bytes;
    protocol::encode_frame(header_of(c), positions_of(c["positions"]), bytes);
    const std::string golden = test::read_file(test::protocol_path("fixtures/frames/" + c["file"].get<std::string>()));
    EXPECT_EQ(bytes.size(), golden.size()) << c["file"];
    EXPECT_TRUE(bytes == golden) << c["file"] << " differs from the server's encoding";
  }
}

TEST(FrameCodec, GoldenFramesDecodeToTheirDescription) {
  for (const json& c : test::read_json("fixtures/frames/frames.json")) {
    const std::string golden = test::read_file(test::protocol_path("fixtures/frames/" + c["file"].get<std::string>()));
    std::string why;
    const auto frame = protocol::decode_frame(golden.data(), golden.size(), &why);
    ASSERT_TRUE(frame) << why;
    const protocol::FrameHeader& h = frame->header;
    EXPECT_EQ(h.version, protocol::kVersion);
    EXPECT_EQ(h.frame, c["frame"].get<std::uint32_t>());
    EXPECT_EQ(h.cloth, c["cloth"].get<std::uint32_t>());
    EXPECT_EQ(h.time, c["time"].get<double>());
    EXPECT_EQ(h.flags, c["flags"].get<std::uint32_t>());
    EXPECT_EQ(golden.size() % 4, 0u);
    const Field3 x = positions_of(c["positions"]);
    ASSERT_EQ(h.vertex_count, static_cast<std::uint32_t>(x.rows()));
    for (Eigen::Index k = 0; k < x.rows(); ++k)
      for (int a = 0; a < 3; ++a) {
        const double decoded = frame->positions[static_cast<std::size_t>(3 * k + a)];
        EXPECT_LE(h.lo[a], x(k, a));
        EXPECT_GE(h.hi[a], x(k, a));
        // f32: the float32 nearest; q16: within half a quantisation step (plus float32 rounding).
        const double bound =
            h.encoding == Encoding::f32 ? std::abs(x(k, a)) * 6e-8 : (double(h.hi[a]) - h.lo[a]) / 131070.0 + 1e-7;
        EXPECT_LE(std::abs(decoded - x(k, a)), bound) << c["file"] << " vertex " << k << " axis " << a;
      }
  }
}

TEST(FrameCodec, HeaderFieldsSitAtTheirDocumentedOffsets) {
  Field3 x(2, 3);
  x << 1, 2, 3, 4, 5, 6;
  protocol::FrameHeader h;
  h.version = 1;
  h.frame = 0x01020304;
  h.cloth = 9;
  h.time = 2.5;
  std::string bytes;
  protocol::encode_frame(h, x, bytes);
  ASSERT_EQ(bytes.size(), 64u + 24u);
  EXPECT_EQ(bytes.substr(0, 4), "DRPF");
  auto u32 = [&](std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  auto f32 = [&](std::size_t at) {
    float v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  EXPECT_EQ(static_cast<unsigned char>(bytes[4]), 1);  // version, little-endian
  EXPECT_EQ(u32(8), 0x01020304u);
  EXPECT_EQ(static_cast<unsigned char>(bytes[8]), 0x04);
  EXPECT_EQ(u32(12), 9u);
  double t;
  std::memcpy(&t, bytes.data() + 16, 8);
  EXPECT_EQ(t, 2.5);
  EXPECT_EQ(u32(24), 2u);
  EXPECT_EQ(u32(28), 64u);
  EXPECT_EQ(f32(32), 1.0f);
  EXPECT_EQ(f32(56 - 4), 6.0f);       // hi z
  EXPECT_EQ(f32(64), 1.0f);           // vertex 0 x
  EXPECT_EQ(f32(64 + 12 + 8), 6.0f);  // vertex 1 z
}

TEST(FrameCodec, Q16ErrorStaysUnderHalfAStepOnARandomCloth) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 5.0);
  Field3 x(4097, 3);
  for (Eigen::Index k = 0; k < x.rows(); ++k)
    for (int a = 0; a < 3; ++a) x(k, a) = u(rng) * (a + 1);
  protocol::FrameHeader h;
  h.encoding = Encoding::q16;
  std::string bytes;
  protocol::encode_frame(h, x, bytes);
  EXPECT_EQ(bytes.size(), protocol::frame_bytes(Encoding::q16, 4097));
  EXPECT_EQ(bytes.size() % 4, 0u);
  const auto frame = protocol::decode_frame(bytes.data(), bytes.size());
  ASSERT_TRUE(frame);
  for (int a = 0; a < 3; ++a) {
    const double step = (double(frame->header.hi[a]) - frame->header.lo[a]) / 65535.0;
    double worst = 0;
    for (Eigen::Index k = 0; k < x.rows(); ++k)
      worst = std::max(worst, std::abs(frame->positions[static_cast<std::size_t>(3 * k + a)] - x(k, a)));
    EXPECT_LE(worst, 0.5 * step + 4e-7 * (a + 1) * 5) << "axis " << a;
    EXPECT_GT(worst, 0.25 * step) << "axis " << a << ": the test should exercise the rounding";
  }
}

TEST(FrameCodec, MalformedFramesAreRefusedWithAReason) {
  Field3 x = Field3::Zero(3, 3);
  std::string bytes;
  protocol::encode_frame(protocol::FrameHeader{}, x, bytes);
  std::string why;
  EXPECT_FALSE(protocol::decode_frame(bytes.data(), 63, &why));
  EXPECT_EQ(why, "shorter than the 64-byte header");
  EXPECT_FALSE(protocol::decode_frame(bytes.data(), bytes.size() - 4, &why));
  EXPECT_EQ(why, "size does not match the vertex count");
  std::string bad = bytes;
  bad[0] = 'X';
  EXPECT_FALSE(protocol::decode_frame(bad.data(), bad.size(), &why));
  EXPECT_EQ(why, "bad magic");
  bad = bytes;
  bad[6] = 7;
  EXPECT_FALSE(protocol::decode_frame(bad.data(), bad.size(), &why));
  EXPECT_EQ(why, "unknown encoding");
}

}  // namespace
}  // namespace drape
