//! Four f32 lanes, one per HMM state, for the Viterbi recursion.
//!
//! Each lane does exactly the IEEE operation the scalar recursion would do on that state (add,
//! compare, select), so the result is bit-identical whether the lanes are a wasm `v128` (built
//! with `simd128`) or a plain array (native, where LLVM vectorises it on its own, and wasm
//! without `simd128`).

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod imp {
    use core::arch::wasm32::{
        f32x4, f32x4_add, f32x4_extract_lane, f32x4_ge, i32x4_shuffle, v128, v128_bitselect,
        v128_load,
    };

    /// Four lanes in one wasm SIMD register.
    #[derive(Clone, Copy)]
    pub struct Lanes(v128);

    impl Lanes {
        #[inline(always)]
        pub fn new(values: [f32; 4]) -> Self {
            Self(f32x4(values[0], values[1], values[2], values[3]))
        }

        /// Loads `values[..4]`; the caller's slice holds at least four values.
        #[inline(always)]
        pub fn load(values: &[f32]) -> Self {
            let four: &[f32; 4] = values[..4].try_into().unwrap_or(&[f32::NEG_INFINITY; 4]);
            // SAFETY: `four` is a valid, readable [f32; 4]; v128_load has no alignment
            // requirement.
            Self(unsafe { v128_load(four.as_ptr().cast::<v128>()) })
        }

        #[inline(always)]
        pub fn add(self, other: Self) -> Self {
            Self(f32x4_add(self.0, other.0))
        }

        /// `[fill, a0, a1, a2]`: lane `s` gets lane `s - 1`.
        #[inline(always)]
        pub fn shift_up(self, fill: Self) -> Self {
            Self(i32x4_shuffle::<0, 4, 5, 6>(fill.0, self.0))
        }

        /// Per lane `if self >= other { self } else { other }`.
        #[inline(always)]
        pub fn max_prefer_self(self, other: Self) -> Self {
            Self(v128_bitselect(self.0, other.0, f32x4_ge(self.0, other.0)))
        }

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
}

#[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
mod imp {
    /// Four lanes as an array.
    #[derive(Clone, Copy)]
    pub struct Lanes([f32; 4]);

    impl Lanes {
        #[inline(always)]
        pub fn new(values: [f32; 4]) -> Self {
            Self(values)
        }

        /// Loads `values[..4]`; the caller's slice holds at least four values.
        #[inline(always)]
        pub fn load(values: &[f32]) -> Self {
            Self(values[..4].try_into().unwrap_or([f32::NEG_INFINITY; 4]))
        }

        #[inline(always)]
        pub fn add(self, other: Self) -> Self {
            Self(core::array::from_fn(|i| self.0[i] + other.0[i]))
        }

        /// `[fill, a0, a1, a2]`: lane `s` gets lane `s - 1`.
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

        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
    }
}

pub use imp::Lanes;
