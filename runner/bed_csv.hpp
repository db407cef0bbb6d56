// Beds as CSV, to and from other codes: one disk per line, "x,y,radius" or "x,y,radius,body"
// in metres (disks sharing a body id are one clump). The first line that is not blank or a
// comment may be a header (no field of it a number); '#' starts a comment.
#pragma once

#include <string>
#include <vector>

#include "dem/scenes/packing.hpp"

namespace runner {

// Throws std::invalid_argument naming `option`, the file, the line and the bad field.
std::vector<dem::scenes::GivenDisk> read_bed_csv(const std::string& path, const std::string& option);
// "x,y,radius,body" with a header line, every number to the bit (%.17g).
void write_bed_csv(const std::string& path, const std::vector<dem::scenes::GivenDisk>& disks);

}  // namespace runner
