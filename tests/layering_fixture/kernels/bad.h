#include "nn/mlp.h"
