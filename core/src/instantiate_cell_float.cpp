// The cell in float: see instantiate_cell.inc.
#define SIDESTEP_CELL_SCALAR float
#include "instantiate_cell.inc"
