//! The cell grid: which disks (or spheres) can be the next collision partners of a particle.
//!
//! How it works:
//! - The box is cut into nx × ny × nz cells (ny = 1 in 2D, where y does not exist) whose sides
//!   are at least one diameter (times 1 + 1e-6, so rounding at a cell face cannot hide a contact
//!   two cells away), larger when the box is so big for its particles that one-diameter cells
//!   would be mostly empty (at most 8 cells per particle), and along any axis as large as the
//!   caller asks (`with_sides`: the engine makes a dilute box's cells taller, so that disks in
//!   long vertical flights cross fewer of them). A particle can only touch particles
//!   in its own cell and the 8 (2D) or 26 (3D) around it. Cell c = (iz ny + iy) nx + ix, so a
//!   2D grid numbers its cells exactly as before the third axis existed.
//! - Each cell keeps a singly linked list of its disks (insert: O(1); remove walks the cell's
//!   list: a few disks in cells about one diameter wide, and in larger cells never more than
//!   the crossing that moves the disk then predicts against; no allocation). A backward link
//!   would cost 4 bytes per disk for no measurable gain.
//! - A disk leaving its cell is an event (a *cell crossing*, predicted by `toi_disk_cell_*`);
//!   on it, the disk moves to the next cell and is predicted only against the row or column of
//!   cells that just became adjacent.
//! - In x (and y) the grid is periodic (nx ≥ 3, so the 3 × 3 block never repeats a cell) unless
//!   the box has side walls there (`with_closed_sides`); in z it is periodic only when the box
//!   is. Along a closed axis the outer faces are infinite and the block is cut at the ends. A disk that flies across the periodic face keeps its
//!   unwrapped coordinate until its next collision; `image_x`/`image_y`/`image_z` count the
//!   wraps so the cell's faces can be written in that disk's own frame.
//! - Crossing directions: ±1 along x, ±2 along z, ±3 along y.

const NONE: u32 = u32::MAX;

/// A uniform grid of cells with linked lists of disks.
#[derive(Clone, Debug)]
pub struct CellGrid {
    /// Number of cells in x.
    pub nx: usize,
    /// Number of cells in y (1 in 2D).
    pub ny: usize,
    /// Number of cells in z.
    pub nz: usize,
    /// Cell width [m].
    pub cell_w: f64,
    /// Cell depth (along y) [m].
    pub cell_d: f64,
    /// Cell height [m].
    pub cell_h: f64,
    /// Height of the grid's lower edge [m].
    pub z_min: f64,
    /// Whether the grid wraps in z.
    pub periodic_z: bool,
    width: f64,
    depth: f64,
    span_z: f64,
    inv_w: f64,
    inv_d: f64,
    inv_h: f64,
    head: Vec<u32>,
    /// Division by nx and by ny as a multiply and a shift: a cell's column, depth and row
    /// without a division on the hot path, and without a table of 12 bytes per cell.
    div_nx: FastDiv,
    div_ny: FastDiv,
    next: Vec<u32>,
    cell_of: Vec<u32>,
    /// Per disk: number of periodic wraps in x since its coordinates were last re-based.
    pub image_x: Vec<i32>,
    /// Per disk: number of periodic wraps in z since its coordinates were last re-based (empty
    /// when z is not periodic: nothing wraps there).
    pub image_z: Vec<i32>,
    /// Per disk: number of periodic wraps in y (empty in 2D).
    pub image_y: Vec<i32>,
    /// Whether the grid has a y axis.
    three_d: bool,
    /// Whether x (resp. y) is closed by side walls instead of periodic.
    closed_x: bool,
    closed_y: bool,
}

/// The faces of one cell in a particle's own frame, along x, y, z: [lo, hi) on each axis.
/// Faces at the closed ends of a non-periodic axis, and the y faces in 2D, are infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Faces {
    /// Lower faces (x, y, z) [m].
    pub lo: [f64; 3],
    /// Upper faces (x, y, z) [m].
    pub hi: [f64; 3],
}

impl CellGrid {
    /// A grid over [0, width) × [0, depth) × [z_min, z_min + span_z) with cells of side ≥
    /// `min_side`, for `particles` particles (none inserted yet); `depth` is `None` in 2D.
    pub fn new(width: f64, depth: Option<f64>, z_min: f64, span_z: f64, min_side: f64, periodic_z: bool, particles: usize) -> Self {
        Self::with_sides(width, depth, z_min, span_z, [min_side; 3], periodic_z, particles)
    }

    /// A grid like [`CellGrid::new`] whose cells are at least `min_sides` = (x, y, z) across
    /// (each no less than a diameter: cells taller than wide, say, for a bed whose particles
    /// fly mostly up and down).
    pub fn with_sides(
        width: f64,
        depth: Option<f64>,
        z_min: f64,
        span_z: f64,
        min_sides: [f64; 3],
        periodic_z: bool,
        particles: usize,
    ) -> Self {
        let [side_x, side_y, side_z] = min_sides.map(|s| s * (1.0 + 1e-6));
        // A tall or wide box with few disks would need a huge grid of empty cells: cells larger
        // than a diameter (and not square) are still correct, so cap the count at a few per disk.
        let max_cells = (8 * particles).max(1 << 16);
        let nx = ((width / side_x).floor().min(max_cells as f64) as usize).max(1);
        let ny = match depth {
            Some(dy) => ((dy / side_y).floor().min((max_cells / nx) as f64) as usize).max(1),
            None => 1,
        };
        let nz = ((span_z / side_z).floor().min((max_cells / (nx * ny)) as f64) as usize).max(1);
        let three_d = depth.is_some();
        let depth = depth.unwrap_or(1.0);
        let cells = nx * ny * nz;
        CellGrid {
            nx,
            ny,
            nz,
            cell_w: width / nx as f64,
            cell_d: depth / ny as f64,
            cell_h: span_z / nz as f64,
            z_min,
            periodic_z,
            width,
            depth,
            span_z,
            inv_w: nx as f64 / width,
            inv_d: ny as f64 / depth,
            inv_h: nz as f64 / span_z,
            head: vec![NONE; cells],
            div_nx: FastDiv::new(nx as u32),
            div_ny: FastDiv::new(ny as u32),
            next: vec![NONE; particles],
            cell_of: vec![NONE; particles],
            image_x: vec![0; particles],
            image_z: if periodic_z { vec![0; particles] } else { Vec::new() },
            image_y: if three_d { vec![0; particles] } else { Vec::new() },
            three_d,
            closed_x: false,
            closed_y: false,
        }
    }

    /// The same grid closed by side walls along x and/or y (no wrap there: the outer faces are
    /// infinite and the neighbour blocks stop at the ends).
    pub fn with_closed_sides(mut self, x: bool, y: bool) -> Self {
        self.closed_x = x;
        self.closed_y = y && self.three_d;
        self
    }

    /// Number of cells.
    #[inline]
    pub fn cells(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// Column, depth and row (ix, iy, iz) of cell `c`.
    #[inline(always)]
    pub fn coords(&self, c: usize) -> [usize; 3] {
        let (rest, ix) = self.div_nx.divmod(c as u32);
        let (iz, iy) = self.div_ny.divmod(rest);
        [ix as usize, iy as usize, iz as usize]
    }

    /// The cell containing a point of a 2D grid (x wrapped into the box, z clamped to the grid).
    #[inline]
    pub fn locate(&self, x: f64, z: f64) -> usize {
        self.locate3(x, 0.0, z)
    }

    /// The cell containing a point (x and y wrapped into the box, z clamped to the grid; y is
    /// ignored in 2D).
    #[inline]
    pub fn locate3(&self, x: f64, y: f64, z: f64) -> usize {
        let xw = if (0.0..self.width).contains(&x) { x } else { x - self.width * (x / self.width).floor() };
        // Truncation of a non-negative number is floor, without a libm call.
        let ix = ((xw * self.inv_w) as usize).min(self.nx - 1);
        let iy = if self.three_d {
            let yw = if (0.0..self.depth).contains(&y) { y } else { y - self.depth * (y / self.depth).floor() };
            ((yw * self.inv_d) as usize).min(self.ny - 1)
        } else {
            0
        };
        let mut zr = z - self.z_min;
        if self.periodic_z && !(0.0..self.span_z).contains(&zr) {
            zr -= self.span_z * (zr / self.span_z).floor();
        }
        let iz = if zr <= 0.0 { 0 } else { ((zr * self.inv_h) as usize).min(self.nz - 1) };
        (iz * self.ny + iy) * self.nx + ix
    }

    /// The cell of disk `i`.
    #[inline]
    pub fn cell_of(&self, i: usize) -> usize {
        self.cell_of[i] as usize
    }

    /// Puts disk `i` into cell `c`.
    pub fn insert(&mut self, i: usize, c: usize) {
        let h = self.head[c];
        self.next[i] = h;
        self.head[c] = i as u32;
        self.cell_of[i] = c as u32;
    }

    fn remove(&mut self, i: usize) {
        let c = self.cell_of[i] as usize;
        let after = self.next[i];
        if self.head[c] == i as u32 {
            self.head[c] = after;
            return;
        }
        // The cell's list holds i (the grid's invariant): walk to the disk before it.
        let mut k = self.head[c] as usize;
        while self.next[k] != i as u32 {
            k = self.next[k] as usize;
        }
        self.next[k] = after;
    }

    /// Moves disk `i` to cell `c` (no-op when it is there already).
    pub fn move_to(&mut self, i: usize, c: usize) {
        if self.cell_of[i] as usize != c {
            self.remove(i);
            self.insert(i, c);
        }
    }

    /// The periodic wraps (x, y, z) disk `i` made since its coordinates were last re-based,
    /// reset to none: the caller takes them out of the coordinates (y is 0 in 2D).
    #[inline]
    pub fn take_images(&mut self, i: usize) -> [i32; 3] {
        let ky = if self.three_d { std::mem::take(&mut self.image_y[i]) } else { 0 };
        let kz = if self.periodic_z { std::mem::take(&mut self.image_z[i]) } else { 0 };
        let k = [self.image_x[i], ky, kz];
        self.image_x[i] = 0;
        k
    }

    /// Faces of disk `i`'s cell in that disk's own (unwrapped) frame: (x_lo, x_hi, z_lo, z_hi).
    /// Faces at the closed ends of a non-periodic grid are infinite: nothing to cross there.
    #[inline]
    pub fn faces(&self, i: usize) -> (f64, f64, f64, f64) {
        let f = self.faces3(i);
        (f.lo[0], f.hi[0], f.lo[2], f.hi[2])
    }

    /// Faces of disk `i`'s cell along x, y and z, in its own frame (y infinite in 2D).
    #[inline]
    pub fn faces3(&self, i: usize) -> Faces {
        let c = self.cell_of[i] as usize;
        let [ix, iy, iz] = self.coords(c);
        let x0 = ix as f64 * self.cell_w + self.image_x[i] as f64 * self.width;
        let kz = if self.periodic_z { self.image_z[i] } else { 0 };
        let z0 = self.z_min + iz as f64 * self.cell_h + kz as f64 * self.span_z;
        let (mut zlo, mut zhi) = (z0, z0 + self.cell_h);
        if !self.periodic_z {
            if iz == 0 {
                zlo = f64::NEG_INFINITY;
            }
            if iz == self.nz - 1 {
                zhi = f64::INFINITY;
            }
        }
        let xhi = if ix == self.nx - 1 { (self.image_x[i] as f64 + 1.0) * self.width } else { x0 + self.cell_w };
        let (mut xlo, mut xhi) = (x0, xhi);
        if self.closed_x {
            if ix == 0 {
                xlo = f64::NEG_INFINITY;
            }
            if ix == self.nx - 1 {
                xhi = f64::INFINITY;
            }
        }
        let (ylo, yhi) = if self.three_d {
            let y0 = iy as f64 * self.cell_d + self.image_y[i] as f64 * self.depth;
            let yhi = if iy == self.ny - 1 { (self.image_y[i] as f64 + 1.0) * self.depth } else { y0 + self.cell_d };
            let (mut ylo, mut yhi) = (y0, yhi);
            if self.closed_y {
                if iy == 0 {
                    ylo = f64::NEG_INFINITY;
                }
                if iy == self.ny - 1 {
                    yhi = f64::INFINITY;
                }
            }
            (ylo, yhi)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        Faces { lo: [xlo, ylo, zlo], hi: [xhi, yhi, zhi] }
    }

    /// Moves disk `i` one cell along x (`dir` = ±1), z (±2) or y (±3), wrapping where periodic.
    pub fn cross(&mut self, i: usize, dir: i8) {
        let c = self.cell_of[i] as usize;
        let [ix, iy, iz] = self.coords(c);
        let (mut ix, mut iy, mut iz) = (ix as isize, iy as isize, iz as isize);
        match dir {
            3 | -3 => {
                iy += (dir / 3) as isize;
                if iy == self.ny as isize {
                    iy = 0;
                    self.image_y[i] += 1;
                } else if iy < 0 {
                    iy = self.ny as isize - 1;
                    self.image_y[i] -= 1;
                }
            }
            1 | -1 => {
                ix += dir as isize;
                if ix == self.nx as isize {
                    ix = 0;
                    self.image_x[i] += 1;
                } else if ix < 0 {
                    ix = self.nx as isize - 1;
                    self.image_x[i] -= 1;
                }
            }
            _ => {
                iz += (dir / 2) as isize;
                // A closed grid's outer faces are infinite, so no disk crosses them; should one
                // be asked to, it stays in the outer row.
                if iz == self.nz as isize {
                    iz = if self.periodic_z { 0 } else { iz - 1 };
                    if self.periodic_z {
                        self.image_z[i] += 1;
                    }
                } else if iz < 0 {
                    iz = if self.periodic_z { self.nz as isize - 1 } else { 0 };
                    if self.periodic_z {
                        self.image_z[i] -= 1;
                    }
                }
            }
        }
        self.move_to(i, self.index(ix as usize, iy as usize, iz as usize));
    }

    /// The cell at column ix, depth iy, row iz.
    #[inline(always)]
    fn index(&self, ix: usize, iy: usize, iz: usize) -> usize {
        (iz * self.ny + iy) * self.nx + ix
    }

    /// Periodic column index for ix ∈ [−1, nx] (no division: this is the hot path).
    #[inline]
    fn wrap_x(&self, ix: isize) -> usize {
        wrap_one(ix, self.nx)
    }

    #[inline]
    fn row(&self, iz: isize) -> Option<usize> {
        if self.periodic_z {
            Some(wrap_one(iz, self.nz))
        } else if iz >= 0 && (iz as usize) < self.nz {
            Some(iz as usize)
        } else {
            None
        }
    }

    /// The disks in cell `c`.
    #[inline]
    pub fn members(&self, c: usize) -> Members<'_> {
        Members { next: &self.next, k: self.head[c] }
    }

    /// The 3 × 3 (× 3 in 3D) block of cells around cell `c` (each distinct cell once: narrow
    /// periodic grids with fewer than three cells across have fewer), and how many there are.
    /// Ordered by row, then depth, then column.
    #[inline]
    pub fn near_cells(&self, c: usize) -> ([u32; 27], usize) {
        let [ix, iy, iz] = self.coords(c).map(|k| k as isize);
        let (cols, ncols) = Self::axis_offsets(ix, self.nx, self.closed_x);
        let (deps, ndeps) = Self::axis_offsets(iy, self.ny, self.closed_y);
        let (rows, nrows) = if self.periodic_z {
            Self::offsets(iz, self.nz)
        } else {
            let mut r = [0usize; 3];
            let mut k = 0;
            for dz in -1..=1 {
                if let Some(row) = self.row(iz + dz) {
                    r[k] = row;
                    k += 1;
                }
            }
            (r, k)
        };
        let mut out = [0u32; 27];
        let mut k = 0;
        for &r in &rows[..nrows] {
            for &dep in &deps[..ndeps] {
                for &col in &cols[..ncols] {
                    out[k] = self.index(col, dep, r) as u32;
                    k += 1;
                }
            }
        }
        (out, k)
    }

    /// The indices i − 1, i, i + 1 along an axis of n cells: modulo n when periodic, those
    /// inside [0, n) when closed.
    #[inline]
    fn axis_offsets(i: isize, n: usize, closed: bool) -> ([usize; 3], usize) {
        if !closed {
            return Self::offsets(i, n);
        }
        let mut out = [0usize; 3];
        let mut k = 0;
        for j in i - 1..=i + 1 {
            if j >= 0 && (j as usize) < n {
                out[k] = j as usize;
                k += 1;
            }
        }
        (out, k)
    }

    /// The distinct periodic indices i − 1, i, i + 1 modulo n.
    #[inline]
    fn offsets(i: isize, n: usize) -> ([usize; 3], usize) {
        if n >= 3 {
            ([wrap_one(i - 1, n), i as usize, wrap_one(i + 1, n)], 3)
        } else if n == 2 {
            ([0, 1, 0], 2)
        } else {
            ([0, 0, 0], 1)
        }
    }

    /// The cells that became adjacent when a disk entered cell `c` by a crossing in direction
    /// `dir` (±1 along x, ±2 along z, ±3 along y): the far face of its new block of cells (a
    /// column or row of 3 in 2D, a layer of 3 × 3 in 3D).
    #[inline]
    pub fn new_near_cells(&self, c: usize, dir: i8) -> ([u32; 9], usize) {
        let [ix, iy, iz] = self.coords(c).map(|k| k as isize);
        // The depths of the block: just iy in 2D.
        let (deps, ndeps) = if self.three_d { Self::axis_offsets(iy, self.ny, self.closed_y) } else { ([0, 0, 0], 1) };
        let mut out = [0u32; 9];
        let mut k = 0;
        match dir {
            1 | -1 => {
                let far = ix + dir as isize;
                if self.closed_x && (far < 0 || far >= self.nx as isize) {
                    return (out, 0);
                }
                let col = self.wrap_x(far);
                for dz in -1..=1 {
                    if let Some(r) = self.row(iz + dz) {
                        for &dep in &deps[..ndeps] {
                            out[k] = self.index(col, dep, r) as u32;
                            k += 1;
                        }
                    }
                }
            }
            3 | -3 => {
                let far = iy + (dir / 3) as isize;
                if self.closed_y && (far < 0 || far >= self.ny as isize) {
                    return (out, 0);
                }
                let dep = wrap_one(far, self.ny);
                let (cols, ncols) = Self::axis_offsets(ix, self.nx, self.closed_x);
                for dz in -1..=1 {
                    if let Some(r) = self.row(iz + dz) {
                        for &col in &cols[..ncols] {
                            out[k] = self.index(col, dep, r) as u32;
                            k += 1;
                        }
                    }
                }
            }
            _ => {
                if let Some(r) = self.row(iz + (dir / 2) as isize) {
                    for &dep in &deps[..ndeps] {
                        for dx in -1..=1 {
                            let col = ix + dx;
                            if self.closed_x && (col < 0 || col >= self.nx as isize) {
                                continue;
                            }
                            out[k] = self.index(self.wrap_x(col), dep, r) as u32;
                            k += 1;
                        }
                    }
                }
            }
        }
        (out, k)
    }

    /// The cells within `reach` = (k_x, k_y, k_z) cells of cell `c` along each axis, each
    /// distinct cell once (an axis with fewer than 2k + 1 cells, when periodic, is taken whole;
    /// a closed one is cut at its ends), into `out`. The neighbourhood of a particle larger
    /// than a cell (a large intruder among small grains): its partners' centres lie within
    /// k cells of its own, k = ⌈(R + r_max) / cell side⌉.
    pub fn block(&self, c: usize, reach: [usize; 3], out: &mut Vec<u32>) {
        out.clear();
        let [ix, iy, iz] = self.coords(c);
        let cols = AxisSpan::around(ix, reach[0], self.nx, !self.closed_x);
        let deps = if self.three_d { AxisSpan::around(iy, reach[1], self.ny, !self.closed_y) } else { AxisSpan::single(0) };
        let rows = AxisSpan::around(iz, reach[2], self.nz, self.periodic_z);
        for r in rows.iter() {
            for dep in deps.iter() {
                for col in cols.iter() {
                    out.push(self.index(col, dep, r) as u32);
                }
            }
        }
    }

    /// The cells that came within `reach` of a particle that entered cell `c` by a crossing in
    /// direction `dir` (±1 along x, ±2 along z, ±3 along y): the far face of its new
    /// [`block`](Self::block), none when the block already spans that whole axis.
    pub fn new_block_cells(&self, c: usize, dir: i8, reach: [usize; 3], out: &mut Vec<u32>) {
        out.clear();
        let [ix, iy, iz] = self.coords(c);
        let (axis, sign) = match dir {
            1 | -1 => (0, dir as isize),
            3 | -3 => (1, (dir / 3) as isize),
            _ => (2, (dir / 2) as isize),
        };
        let here = [ix, iy, iz];
        let (n, periodic) = [(self.nx, !self.closed_x), (self.ny, !self.closed_y), (self.nz, self.periodic_z)][axis];
        let k = reach[axis];
        if periodic && 2 * k + 1 >= n {
            return;
        }
        let far = here[axis] as isize + sign * k as isize;
        let far = if periodic {
            far.rem_euclid(n as isize) as usize
        } else if far < 0 || far >= n as isize {
            return;
        } else {
            far as usize
        };
        let span = |a: usize| {
            if a == axis {
                AxisSpan::single(far)
            } else if a == 1 && !self.three_d {
                AxisSpan::single(0)
            } else {
                let (n, periodic) = [(self.nx, !self.closed_x), (self.ny, !self.closed_y), (self.nz, self.periodic_z)][a];
                AxisSpan::around(here[a], reach[a], n, periodic)
            }
        };
        let (cols, deps, rows) = (span(0), span(1), span(2));
        for r in rows.iter() {
            for dep in deps.iter() {
                for col in cols.iter() {
                    out.push(self.index(col, dep, r) as u32);
                }
            }
        }
    }

    /// Bytes of memory held.
    pub fn memory_bytes(&self) -> usize {
        4 * (self.head.capacity()
            + self.next.capacity()
            + self.cell_of.capacity()
            + self.image_x.capacity()
            + self.image_z.capacity()
            + self.image_y.capacity())
    }
}

/// The persistent part of a grid: its lists and wrap counts (the geometry follows from the
/// config). What a checkpoint stores; `NONE` (u32::MAX) ends a list.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[doc(hidden)]
pub struct CellLinks {
    pub head: Vec<u32>,
    pub next: Vec<u32>,
    pub cell_of: Vec<u32>,
    pub image_x: Vec<i32>,
    /// Empty when z is not periodic.
    pub image_z: Vec<i32>,
    /// Empty in 2D.
    pub image_y: Vec<i32>,
}

impl CellGrid {
    /// A copy of the lists and wrap counts.
    pub fn links(&self) -> CellLinks {
        CellLinks {
            head: self.head.clone(),
            next: self.next.clone(),
            cell_of: self.cell_of.clone(),
            image_x: self.image_x.clone(),
            image_z: self.image_z.clone(),
            image_y: self.image_y.clone(),
        }
    }

    /// Installs lists from outside (a checkpoint) into this grid, after verifying that they
    /// are lists of this grid: every length, every index in range, each disk in exactly one
    /// list (the one of the cell it records), no cycle. On
    /// refusal the grid is unchanged and the message says what is wrong.
    pub fn restore(&mut self, links: CellLinks) -> Result<(), String> {
        let (cells, n) = (self.cells(), self.next.len());
        for (name, len, want) in [
            ("head", links.head.len(), cells),
            ("next", links.next.len(), n),
            ("cell_of", links.cell_of.len(), n),
            ("image_x", links.image_x.len(), n),
            ("image_z", links.image_z.len(), if self.periodic_z { n } else { 0 }),
            ("image_y", links.image_y.len(), if self.three_d { n } else { 0 }),
        ] {
            if len != want {
                return Err(format!("cell grid: {name} has {len} entries, expected {want}"));
            }
        }
        if (self.closed_x && links.image_x.iter().any(|&k| k != 0)) || (self.closed_y && links.image_y.iter().any(|&k| k != 0)) {
            return Err("cell grid: periodic wraps along an axis closed by side walls".into());
        }
        let in_range = |name: &str, v: &[u32]| match v.iter().position(|&k| k != NONE && k as usize >= n) {
            Some(i) => Err(format!("cell grid: {name}[{i}] = {} is not a disk index (N = {n})", v[i])),
            None => Ok(()),
        };
        in_range("head", &links.head)?;
        in_range("next", &links.next)?;
        if let Some(i) = links.cell_of.iter().position(|&c| c as usize >= cells) {
            return Err(format!("cell grid: disk {i} is in cell {}, the grid has {cells} cells", links.cell_of[i]));
        }
        let mut seen = vec![false; n];
        let mut count = 0usize;
        for (c, &h) in links.head.iter().enumerate() {
            let mut k = h;
            while k != NONE {
                let i = k as usize;
                if seen[i] {
                    return Err(format!("cell grid: disk {i} is reached twice (a cycle or a shared tail in the list of cell {c})"));
                }
                seen[i] = true;
                count += 1;
                if links.cell_of[i] as usize != c {
                    return Err(format!("cell grid: disk {i} is in the list of cell {c} but records cell {}", links.cell_of[i]));
                }
                k = links.next[i];
            }
        }
        if count != n {
            let i = seen.iter().position(|&s| !s).unwrap_or(0);
            return Err(format!("cell grid: disk {i} is in no cell list"));
        }
        let CellLinks { head, next, cell_of, image_x, image_z, image_y } = links;
        (self.head, self.next, self.cell_of) = (head, next, cell_of);
        (self.image_x, self.image_z, self.image_y) = (image_x, image_z, image_y);
        Ok(())
    }
}

/// Division of u32 numerators by a fixed divisor d as one 64 × 64 → 128-bit multiply and a
/// shift: q = ⌊M n / 2⁶⁴⌋ with M = ⌈2⁶⁴ / d⌉ is exact for every n and d < 2³² (Lemire, Kaser &
/// Kurz, "Faster remainder by direct computation", Softw. Pract. Exp. 49 (2019)).
#[derive(Clone, Copy, Debug)]
struct FastDiv {
    d: u32,
    m: u64,
}

impl FastDiv {
    fn new(d: u32) -> Self {
        assert!(d > 0, "a grid has at least one cell along each axis");
        // d = 1 would need M = 2⁶⁴; the quotient is then n itself.
        FastDiv { d, m: if d == 1 { 0 } else { u64::MAX / d as u64 + 1 } }
    }

    /// (n / d, n % d).
    #[inline(always)]
    fn divmod(self, n: u32) -> (u32, u32) {
        let q = if self.d == 1 { n } else { ((self.m as u128 * n as u128) >> 64) as u32 };
        (q, n - q * self.d)
    }
}

/// i mod n for i ∈ [−1, n], by comparison.
#[inline(always)]
fn wrap_one(i: isize, n: usize) -> usize {
    if i < 0 {
        n - 1
    } else if i as usize >= n {
        i as usize - n
    } else {
        i as usize
    }
}

/// A run of consecutive cell indices along one axis, wrapped modulo `n` when periodic.
#[derive(Clone, Copy, Debug)]
struct AxisSpan {
    start: isize,
    len: usize,
    n: usize,
}

impl AxisSpan {
    /// Index i and the k on either side: the whole axis when periodic and 2k + 1 ≥ n, cut at
    /// the ends when closed.
    fn around(i: usize, k: usize, n: usize, periodic: bool) -> Self {
        let i = i as isize;
        let k = k as isize;
        if periodic {
            if 2 * k + 1 >= n as isize {
                AxisSpan { start: 0, len: n, n }
            } else {
                AxisSpan { start: i - k, len: (2 * k + 1) as usize, n }
            }
        } else {
            let lo = (i - k).max(0);
            let hi = (i + k).min(n as isize - 1);
            AxisSpan { start: lo, len: (hi - lo + 1) as usize, n }
        }
    }

    fn single(i: usize) -> Self {
        AxisSpan { start: i as isize, len: 1, n: isize::MAX as usize }
    }

    fn iter(self) -> impl Iterator<Item = usize> {
        (0..self.len).map(move |m| (self.start + m as isize).rem_euclid(self.n as isize) as usize)
    }
}

/// Iterator over the disks of one cell.
pub struct Members<'a> {
    next: &'a [u32],
    k: u32,
}

impl Iterator for Members<'_> {
    type Item = usize;
    #[inline]
    fn next(&mut self) -> Option<usize> {
        if self.k == NONE {
            return None;
        }
        let k = self.k as usize;
        self.k = self.next[k];
        Some(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn members(g: &CellGrid, c: usize) -> Vec<usize> {
        let mut m: Vec<usize> = g.members(c).collect();
        m.sort();
        m
    }

    #[test]
    fn fast_division_is_exact() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let divisors = [1u32, 2, 3, 7, 10, 100, 641, 1 << 16, 65_537, 1_000_003, u32::MAX - 1, u32::MAX];
        let drawn: Vec<u32> = (0..200).map(|_| rng.random_range(1..=u32::MAX)).collect();
        for d in divisors.into_iter().chain(drawn) {
            let f = FastDiv::new(d);
            let edges = [0u32, 1, d - 1, d, d.wrapping_add(1), u32::MAX - 1, u32::MAX];
            let numerators: Vec<u32> = (0..2000).map(|_| rng.random::<u32>()).collect();
            for n in edges.into_iter().chain(numerators) {
                assert_eq!(f.divmod(n), (n / d, n % d), "{n} / {d}");
            }
        }
    }

    #[test]
    fn insert_move_and_remove_keep_the_lists() {
        let mut g = CellGrid::new(1.0, None, 0.0, 1.0, 0.1, false, 4);
        assert_eq!((g.nx, g.nz), (9, 9));
        for i in 0..4 {
            g.insert(i, 5);
        }
        assert_eq!(members(&g, 5), vec![0, 1, 2, 3]);
        g.move_to(2, 7); // from the middle of a list
        g.move_to(3, 7); // the head
        g.move_to(0, 7); // the tail
        g.move_to(0, 7); // no-op
        assert_eq!(members(&g, 5), vec![1]);
        assert_eq!(members(&g, 7), vec![0, 2, 3]);
        assert_eq!((g.cell_of(0), g.cell_of(1)), (7, 5));
        g.move_to(1, 7);
        assert!(members(&g, 5).is_empty());
        // What restore() accepts is exactly what the grid keeps.
        let mut h = CellGrid::new(1.0, None, 0.0, 1.0, 0.1, false, 4);
        h.restore(g.links()).unwrap();
        assert_eq!(members(&h, 7), vec![0, 1, 2, 3]);
    }

    #[test]
    fn neighbour_cells_hold_every_pair_within_one_side() {
        // Random points, every pair closer than the minimum side (by the minimum image where
        // periodic) must find each other in the 3 × 3 block, for grids periodic in z or not and
        // for narrow grids with fewer than three cells across.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for &(w, h, side, periodic_z) in
            &[(1.0, 0.6, 0.05, false), (1.0, 0.6, 0.05, true), (0.25, 0.3, 0.1, true), (0.15, 0.5, 0.07, false)]
        {
            let n = 300;
            let mut g = CellGrid::new(w, None, -0.1, h, side, periodic_z, n);
            let pts: Vec<(f64, f64)> = (0..n).map(|_| (rng.random_range(0.0..w), rng.random_range(-0.1..h - 0.1))).collect();
            for (i, &(x, z)) in pts.iter().enumerate() {
                g.insert(i, g.locate(x, z));
            }
            let near = |i: usize| -> Vec<usize> {
                let (cells, k) = g.near_cells(g.cell_of(i));
                let mut v: Vec<usize> = cells[..k].iter().flat_map(|&c| g.members(c as usize)).collect();
                v.sort();
                v
            };
            for i in 0..n {
                let cand = near(i);
                let mut dedup = cand.clone();
                dedup.dedup();
                assert_eq!(cand, dedup, "a disk listed twice among the neighbours");
                for j in 0..n {
                    let mut dx = (pts[i].0 - pts[j].0).abs();
                    dx = dx.min(w - dx);
                    let mut dz = (pts[i].1 - pts[j].1).abs();
                    if periodic_z {
                        dz = dz.min(h - dz);
                    }
                    if dx * dx + dz * dz < side * side {
                        assert!(cand.binary_search(&j).is_ok(), "pair ({i}, {j}) at distance {} missed", (dx * dx + dz * dz).sqrt());
                    }
                }
            }
        }
    }

    #[test]
    fn crossing_the_periodic_faces_wraps_and_counts_images() {
        let mut g = CellGrid::new(1.0, None, 0.0, 1.0, 0.25, true, 1);
        assert_eq!((g.nx, g.nz), (3, 3));
        g.insert(0, g.locate(0.9, 0.9)); // the top-right cell
        assert_eq!(g.cell_of(0), 8);
        let (_, xhi, _, zhi) = g.faces(0);
        assert_eq!((xhi, zhi), (1.0, 1.0));
        g.cross(0, 1);
        assert_eq!(g.cell_of(0), 6);
        assert_eq!(g.image_x[0], 1);
        // In the disk's own frame the new cell lies one period to the right.
        let (xlo, xhi, _, _) = g.faces(0);
        assert!((xlo - 1.0).abs() < 1e-15 && (xhi - (1.0 + 1.0 / 3.0)).abs() < 1e-15, "{xlo} {xhi}");
        g.cross(0, 2);
        assert_eq!((g.cell_of(0), g.image_z[0]), (0, 1));
        g.cross(0, -1);
        g.cross(0, -2);
        assert_eq!((g.cell_of(0), g.image_x[0], g.image_z[0]), (8, 0, 0));
        assert_eq!(g.take_images(0), [0, 0, 0]);
        // Locating wraps x always, z only when periodic.
        assert_eq!(g.locate(-0.1, 1.1), g.locate(0.9, 0.1));
        let closed = CellGrid::new(1.0, None, 0.0, 1.0, 0.25, false, 1);
        assert_eq!(closed.locate(0.5, 5.0), closed.locate(0.5, 0.99));
        assert_eq!(closed.locate(0.5, -5.0), closed.locate(0.5, 0.0));
    }

    #[test]
    fn neighbour_cells_in_3d_hold_every_pair_within_one_side() {
        // As in 2D, with the y axis periodic: every pair closer than the side finds each other
        // in the 3 × 3 × 3 block, and each crossing's new cells are exactly the block's
        // difference.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for &(w, d, h, side, periodic_z) in &[(0.5, 0.4, 0.3, 0.05, false), (0.5, 0.4, 0.3, 0.05, true), (0.2, 0.15, 0.3, 0.07, true)] {
            let n = 400;
            let mut g = CellGrid::new(w, Some(d), -0.1, h, side, periodic_z, n);
            assert_eq!(g.cells(), g.nx * g.ny * g.nz);
            let pts: Vec<[f64; 3]> =
                (0..n).map(|_| [rng.random_range(0.0..w), rng.random_range(0.0..d), rng.random_range(-0.1..h - 0.1)]).collect();
            for (i, p) in pts.iter().enumerate() {
                g.insert(i, g.locate3(p[0], p[1], p[2]));
            }
            for i in 0..n {
                let (cells, k) = g.near_cells(g.cell_of(i));
                let mut cand: Vec<usize> = cells[..k].iter().flat_map(|&c| g.members(c as usize)).collect();
                cand.sort();
                let len = cand.len();
                cand.dedup();
                assert_eq!(cand.len(), len, "a particle listed twice among the neighbours");
                for j in 0..n {
                    let per = |a: f64, l: f64| a.min(l - a);
                    let dx = per((pts[i][0] - pts[j][0]).abs(), w);
                    let dy = per((pts[i][1] - pts[j][1]).abs(), d);
                    let mut dz = (pts[i][2] - pts[j][2]).abs();
                    if periodic_z {
                        dz = per(dz, h);
                    }
                    if dx * dx + dy * dy + dz * dz < side * side {
                        assert!(cand.binary_search(&j).is_ok(), "pair ({i}, {j}) missed");
                    }
                }
            }
            // The new cells of a crossing: the new block minus the old one, when the grid is
            // at least three cells across in every direction.
            if g.nx >= 3 && g.ny >= 3 && g.nz >= 3 {
                for dir in [1i8, -1, 2, -2, 3, -3] {
                    let i = (0..n).find(|&i| {
                        let c = g.cell_of(i);
                        let [ix, iy, iz] = g.coords(c);
                        (1..g.nx - 1).contains(&ix) && (1..g.ny - 1).contains(&iy) && (2..g.nz - 2).contains(&iz)
                    });
                    let Some(i) = i else { continue };
                    let before: std::collections::BTreeSet<u32> = {
                        let (c, k) = g.near_cells(g.cell_of(i));
                        c[..k].iter().copied().collect()
                    };
                    let mut h2 = g.clone();
                    h2.cross(i, dir);
                    let (c, k) = h2.near_cells(h2.cell_of(i));
                    let after: std::collections::BTreeSet<u32> = c[..k].iter().copied().collect();
                    let (nc, nk) = h2.new_near_cells(h2.cell_of(i), dir);
                    let fresh: std::collections::BTreeSet<u32> = nc[..nk].iter().copied().collect();
                    assert_eq!(fresh, after.difference(&before).copied().collect(), "direction {dir}");
                }
            }
        }
    }

    #[test]
    fn crossing_the_periodic_y_faces_wraps_and_counts_images() {
        let mut g = CellGrid::new(1.0, Some(1.0), 0.0, 1.0, 0.25, false, 1);
        assert_eq!((g.nx, g.ny, g.nz), (3, 3, 3));
        g.insert(0, g.locate3(0.5, 0.9, 0.5));
        let f = g.faces3(0);
        assert_eq!(f.hi[1], 1.0);
        g.cross(0, 3);
        assert_eq!(g.image_y[0], 1);
        let f = g.faces3(0);
        assert!((f.lo[1] - 1.0).abs() < 1e-15, "{f:?}");
        assert_eq!(g.cell_of(0), g.locate3(0.5, 0.1, 0.5));
        assert_eq!(g.take_images(0), [0, 1, 0]);
        assert_eq!(g.locate3(0.5, -0.1, 0.5), g.locate3(0.5, 0.9, 0.5));
        let mut h = CellGrid::new(1.0, Some(1.0), 0.0, 1.0, 0.25, false, 1);
        h.restore(g.links()).unwrap();
        let mut flat = CellGrid::new(1.0, None, 0.0, 1.0, 0.25, false, 1);
        assert!(flat.restore(g.links()).is_err(), "3D links are not a 2D grid's");
    }
}
