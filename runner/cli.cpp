#include "runner/cli.hpp"

namespace runner {

int g_exit_code = 0;

}  // namespace runner
