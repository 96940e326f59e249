#pragma once
// C3D layout constants shared by the reader, the writer and the format sniff (internal to
// core/io). Source: the c3d.org User Guide, cross-checked against ezc3d, BTK and py-c3d on the
// c3d.org samples (docs/c3d-format.md).

#include <cstddef>
#include <cstdint>

namespace mocapnoise::c3d {

// The header, the parameter section and the data section are counted in 512-byte blocks,
// numbered from 1 (block 1 is the header).
inline constexpr uint64_t kBlockBytes = 512;

// Header byte 1 is 0x50 ('P') in every C3D file: the signature the format sniff and the
// reader check.
inline constexpr uint8_t kKeyByte = 0x50;

// Byte offsets of the header words in block 1; 16-bit words unless noted.
namespace header {
inline constexpr uint64_t kParameterBlock = 0;  // byte: block number of the parameter section
inline constexpr uint64_t kKey = 1;             // byte: kKeyByte
inline constexpr uint64_t kPoints = 2;          // 3D points per frame
inline constexpr uint64_t kAnalogTotal = 4;     // analog samples per 3D frame, all channels
inline constexpr uint64_t kFirstFrame = 6;
inline constexpr uint64_t kLastFrame = 8;        // kLongTrialFrames when the trial is longer
inline constexpr uint64_t kMaxGap = 10;          // interpolation gap (not used)
inline constexpr uint64_t kScale = 12;           // float: 3D scale; negative means float storage
inline constexpr uint64_t kDataStart = 16;       // block number of the data section
inline constexpr uint64_t kAnalogPerFrame = 18;  // analog samples per channel per 3D frame
inline constexpr uint64_t kRate = 20;            // float: 3D frame rate in Hz
}  // namespace header

// The parameter section's own 4-byte header; its records start after it.
namespace parameter_section {
inline constexpr uint64_t kBlockCount = 2;  // byte: parameter blocks (0 in some writers)
inline constexpr uint64_t kProcessor = 3;   // byte: a processor code below
inline constexpr uint64_t kFirstRecord = 4;
}  // namespace parameter_section

// Processor codes (83 + the processor type) that select byte order and float format: Intel
// (little-endian IEEE), DEC (VAX F-float) and MIPS (big-endian IEEE).
inline constexpr uint8_t kProcessorIntel = 84;
inline constexpr uint8_t kProcessorDec = 85;
inline constexpr uint8_t kProcessorMips = 86;
// Some old writers store the bare processor type instead; the reader and the format sniff
// accept it too.
inline constexpr uint8_t kProcessorTypeIntel = 1;
inline constexpr uint8_t kProcessorTypeDec = 2;
inline constexpr uint8_t kProcessorTypeMips = 3;

inline constexpr bool IsProcessorCode(uint8_t code) {
  return (code >= kProcessorIntel && code <= kProcessorMips) ||
         (code >= kProcessorTypeIntel && code <= kProcessorTypeMips);
}

// Parameter data types (the byte after a parameter's next-record offset); |type| is the
// element size in bytes.
inline constexpr int kTypeChar = -1;
inline constexpr int kTypeByte = 1;
inline constexpr int kTypeInt16 = 2;
inline constexpr int kTypeFloat = 4;
inline constexpr int kMaxDimensions = 7;

// Dimensions and the parameter block count are single bytes: one LABELS parameter names at
// most this many points (LABELS2, LABELS3... hold the rest).
inline constexpr size_t kMaxByteCount = 255;

// Header words and POINT:FRAMES are 16-bit: counts above this do not fit in them.
inline constexpr uint32_t kMaxWord = 65535;

// Long-trial marker (docs/c3d-format.md §6): POINT:FRAMES or the header's last frame at this value
// means the real range is in TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD (two words each) or
// POINT:LONG_FRAMES.
inline constexpr uint32_t kLongTrialFrames = 65535;

}  // namespace mocapnoise::c3d
