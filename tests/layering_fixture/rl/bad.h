#include "research/toy.h"
