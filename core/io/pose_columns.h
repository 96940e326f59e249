#pragma once
// 6DOF poses in the text readers (internal to core/io; layouts: docs/c3d-format.md §12).

#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/io.h"

namespace mocapnoise::io_internal {

// Plain CSV: moves the columns of each 6DOF body (NAME.tx|ty|tz with NAME.qw|qx|qy|qz,
// NAME.R11..R33 or NAME.euler_SEQ_1|2|3) out of rec.columns into its pose channels
// (AddPoseChannels). `headers` are the header row's fields, at line `header_line` (1-based),
// and frame_line[k] the line of frame k's row (0: none, e.g. resampled), for error positions.
void ExtractPoseColumns(const std::vector<std::string>& headers, size_t header_line,
                        const std::vector<size_t>& frame_line, const std::string& name,
                        Recording& rec);

// Before --resample takes cell means of the plain CSV's columns (`values[c]` under
// `headers[c]`): each complete NAME.euler_SEQ_1..3 group becomes quaternion columns (NAME.qx,
// .qy, .qz in the angles' places, NAME.qw appended to headers and values), and each
// NAME.qw|qx|qy|qz row is put on the previous row's side (q and -q are one rotation), so that a
// mean or a bridge is one of rotations, lying between neighbouring ones. Throws InputError
// naming `name` and frame_line[k] for a row with only some of a group's Euler angles.
void ContinuePoseColumns(std::vector<std::string>& headers,
                         std::vector<std::vector<double>>& values, const std::string& name,
                         const std::vector<size_t>& frame_line);

// Vicon Nexus "Segments" section, whose "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ..." row is
// lines[component_row]: its poses appended to `rec` (whose frames, rate and first frame number
// it sets when rec has no frames yet, and must match otherwise).
void ReadViconSegments(const std::vector<std::string_view>& lines, size_t component_row,
                       const std::string& name, const ReadOptions& options, Recording& rec);

// Qualisys QTM 6DOF TSV export (DATA_INCLUDED 6D).
Recording ReadQtm6d(const std::vector<std::string_view>& lines, const std::string& name,
                    const ReadOptions& options);

// Whether a text file is a QTM TSV export (its first line is NO_OF_FRAMES<TAB>...).
bool LooksLikeQtmTsv(std::string_view text);

}  // namespace mocapnoise::io_internal
