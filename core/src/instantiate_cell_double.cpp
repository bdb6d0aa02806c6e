// The cell in double: see instantiate_cell.inc.
#define SIDESTEP_CELL_SCALAR double
#include "instantiate_cell.inc"
