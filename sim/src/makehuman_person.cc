#include "scanimate/sim/people.h"
