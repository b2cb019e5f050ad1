#include "magcal/version.h"

namespace magcal {

const char* version() { return MAGCAL_VERSION_STRING; }

}  // namespace magcal
