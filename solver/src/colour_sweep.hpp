// Symmetric Gauss-Seidel sweeps over the LU-SGS colouring (Mesh::block_start, colour_start):
// colours forward with the cells of each block in order, then colours backward with the cells
// reversed. Blocks of one colour share no face, so threads relax them at once and the result does
// not depend on the thread count. relax(c, forward) updates cell c from the latest values of its
// neighbours; forward says which pass it is in. The cells are numbered colour 0 first, each block in
// order (ordering.cpp), so in the forward pass exactly the neighbours j < c have been relaxed before
// c, and the backward pass is the forward order reversed.
// The one sweep loop of the mean flow's extra LU-SGS sweeps and of the SA update.
#pragma once

#include "fosc.hpp"

namespace fosc {

template <class Relax>
void symmetric_colour_sweeps(const Mesh& m, int nsweep, const Relax& relax) {
  const int ncol = (int)m.colour_start.size() - 1;
#pragma omp parallel
  for (int sw = 0; sw < nsweep; ++sw) {
    for (int col = 0; col < ncol; ++col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk)
        for (int c = m.block_start[bk]; c < m.block_start[bk + 1]; ++c) relax(c, true);
    }
    for (int col = ncol - 1; col >= 0; --col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk)
        for (int c = m.block_start[bk + 1] - 1; c >= m.block_start[bk]; --c) relax(c, false);
    }
  }
}

}  // namespace fosc
