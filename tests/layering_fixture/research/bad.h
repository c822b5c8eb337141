#include "apps/cli.h"
