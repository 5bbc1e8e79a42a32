//! Four f32 lanes: the four states of an HMM in the Viterbi recursion, four butterflies of the
//! FFT.
//!
//! Each lane does exactly the IEEE operation scalar code would do (add, subtract, multiply,
//! compare, select; never a fused multiply-add), so the result is bit-identical whether the
//! lanes are a wasm `v128` (built with `simd128`) or a plain array (native, where LLVM
//! vectorises it on its own, and wasm without `simd128`).

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod imp {
    use core::arch::wasm32::{
        f32x4, f32x4_add, f32x4_extract_lane, f32x4_ge, f32x4_mul, f32x4_splat, f32x4_sub,
        i32x4_shuffle, v128, v128_bitselect, v128_load, v128_store,
    };

    /// Four lanes in one wasm SIMD register.
    #[derive(Clone, Copy)]
    pub struct Lanes(v128);

    impl Lanes {
        /// The lanes `values`.
        #[inline(always)]
        pub fn new(values: [f32; 4]) -> Self {
            Self(f32x4(values[0], values[1], values[2], values[3]))
        }

        /// `value` in every lane.
        #[inline(always)]
        pub fn splat(value: f32) -> Self {
            Self(f32x4_splat(value))
        }

        /// Loads `values[..4]` (`-inf` in every lane when the slice is shorter).
        #[inline(always)]
        pub fn load(values: &[f32]) -> Self {
            match values.get(..4) {
                // SAFETY: `four` is a readable run of four f32; v128_load has no alignment
                // requirement.
                Some(four) => Self(unsafe { v128_load(four.as_ptr().cast::<v128>()) }),
                None => Self::splat(f32::NEG_INFINITY),
            }
        }

        /// Stores the lanes into `out[..4]` (nothing when the slice is shorter).
        #[inline(always)]
        pub fn store(self, out: &mut [f32]) {
            if let Some(four) = out.get_mut(..4) {
                // SAFETY: `four` is a writable run of four f32; v128_store has no alignment
                // requirement.
                unsafe { v128_store(four.as_mut_ptr().cast::<v128>(), self.0) }
            }
        }

        /// `[fill0, a0, a1, a2]`: lane `s` gets lane `s - 1`.
        #[inline(always)]
        pub fn shift_up(self, fill: Self) -> Self {
            Self(i32x4_shuffle::<0, 4, 5, 6>(fill.0, self.0))
        }

        /// Per lane `if self >= other { self } else { other }`.
        #[inline(always)]
        pub fn max_prefer_self(self, other: Self) -> Self {
            Self(v128_bitselect(self.0, other.0, f32x4_ge(self.0, other.0)))
        }

        /// Rows to columns: lane `l` of result `r` is lane `r` of `rows[l]`.
        #[inline(always)]
        pub fn transpose(rows: [Self; 4]) -> [Self; 4] {
            let [a, b, c, d] = rows.map(|r| r.0);
            let ab_lo = i32x4_shuffle::<0, 4, 1, 5>(a, b);
            let ab_hi = i32x4_shuffle::<2, 6, 3, 7>(a, b);
            let cd_lo = i32x4_shuffle::<0, 4, 1, 5>(c, d);
            let cd_hi = i32x4_shuffle::<2, 6, 3, 7>(c, d);
            [
                Self(i32x4_shuffle::<0, 1, 4, 5>(ab_lo, cd_lo)),
                Self(i32x4_shuffle::<2, 3, 6, 7>(ab_lo, cd_lo)),
                Self(i32x4_shuffle::<0, 1, 4, 5>(ab_hi, cd_hi)),
                Self(i32x4_shuffle::<2, 3, 6, 7>(ab_hi, cd_hi)),
            ]
        }

        /// The lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            [
                f32x4_extract_lane::<0>(self.0),
                f32x4_extract_lane::<1>(self.0),
                f32x4_extract_lane::<2>(self.0),
                f32x4_extract_lane::<3>(self.0),
            ]
        }
    }

    impl core::ops::Add for Lanes {
        type Output = Self;
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            Self(f32x4_add(self.0, other.0))
        }
    }

    impl core::ops::Sub for Lanes {
        type Output = Self;
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            Self(f32x4_sub(self.0, other.0))
        }
    }

    impl core::ops::Mul for Lanes {
        type Output = Self;
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            Self(f32x4_mul(self.0, other.0))
        }
    }
}

#[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
mod imp {
    /// Four lanes as an array.
    #[derive(Clone, Copy)]
    pub struct Lanes([f32; 4]);

    impl Lanes {
        /// The lanes `values`.
        #[inline(always)]
        pub fn new(values: [f32; 4]) -> Self {
            Self(values)
        }

        /// `value` in every lane.
        #[inline(always)]
        pub fn splat(value: f32) -> Self {
            Self([value; 4])
        }

        /// Loads `values[..4]` (`-inf` in every lane when the slice is shorter).
        #[inline(always)]
        pub fn load(values: &[f32]) -> Self {
            Self(
                values
                    .get(..4)
                    .and_then(|four| four.try_into().ok())
                    .unwrap_or([f32::NEG_INFINITY; 4]),
            )
        }

        /// Stores the lanes into `out[..4]` (nothing when the slice is shorter).
        #[inline(always)]
        pub fn store(self, out: &mut [f32]) {
            if let Some(four) = out.get_mut(..4) {
                four.copy_from_slice(&self.0);
            }
        }

        /// `[fill0, a0, a1, a2]`: lane `s` gets lane `s - 1`.
        #[inline(always)]
        pub fn shift_up(self, fill: Self) -> Self {
            Self([fill.0[0], self.0[0], self.0[1], self.0[2]])
        }

        /// Per lane `if self >= other { self } else { other }`.
        #[inline(always)]
        pub fn max_prefer_self(self, other: Self) -> Self {
            Self(core::array::from_fn(|i| {
                if self.0[i] >= other.0[i] {
                    self.0[i]
                } else {
                    other.0[i]
                }
            }))
        }

        /// Rows to columns: lane `l` of result `r` is lane `r` of `rows[l]`.
        #[inline(always)]
        pub fn transpose(rows: [Self; 4]) -> [Self; 4] {
            core::array::from_fn(|r| Self(core::array::from_fn(|l| rows[l].0[r])))
        }

        /// The lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
    }

    impl core::ops::Add for Lanes {
        type Output = Self;
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            Self(core::array::from_fn(|i| self.0[i] + other.0[i]))
        }
    }

    impl core::ops::Sub for Lanes {
        type Output = Self;
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            Self(core::array::from_fn(|i| self.0[i] - other.0[i]))
        }
    }

    impl core::ops::Mul for Lanes {
        type Output = Self;
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            Self(core::array::from_fn(|i| self.0[i] * other.0[i]))
        }
    }
}

pub use imp::Lanes;

#[cfg(test)]
mod tests {
    use super::Lanes;

    #[test]
    fn lane_operations_act_lane_by_lane() {
        let a = Lanes::new([1.0, -2.0, 3.5, f32::NEG_INFINITY]);
        let b = Lanes::new([0.5, 4.0, -1.0, 2.0]);
        assert_eq!((a + b).to_array(), [1.5, 2.0, 2.5, f32::NEG_INFINITY]);
        assert_eq!((a - b).to_array(), [0.5, -6.0, 4.5, f32::NEG_INFINITY]);
        assert_eq!((a * b).to_array(), [0.5, -8.0, -3.5, f32::NEG_INFINITY]);
        assert_eq!(a.max_prefer_self(b).to_array(), [1.0, 4.0, 3.5, 2.0]);
        assert_eq!(
            a.shift_up(Lanes::splat(9.0)).to_array(),
            [9.0, 1.0, -2.0, 3.5]
        );
        let rows = [0, 1, 2, 3].map(|r| Lanes::new([0, 1, 2, 3].map(|l| (4 * r + l) as f32)));
        let columns = Lanes::transpose(rows).map(Lanes::to_array);
        assert_eq!(columns[1], [1.0, 5.0, 9.0, 13.0]);
        let mut out = [0.0; 5];
        Lanes::load(&[1.0, 2.0, 3.0, 4.0, 5.0]).store(&mut out[1..]);
        assert_eq!(out, [0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(Lanes::load(&[1.0]).to_array(), [f32::NEG_INFINITY; 4]);
    }
}
