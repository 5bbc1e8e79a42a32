// Whether a built WebAssembly module uses 128-bit SIMD, read from the module itself: every
// function body of the code section is decoded instruction by instruction and the SIMD ones
// (prefix 0xFD) are counted. A byte scan would not do: 0xFD also occurs inside immediates.
// The `target_features` custom section, when the linker kept it, is reported beside the count.

class Reader {
  constructor(bytes, pos = 0, end = bytes.length) {
    this.b = bytes;
    this.pos = pos;
    this.end = end;
  }

  byte() {
    if (this.pos >= this.end) throw new Error(`unexpected end of data at byte ${this.pos}`);
    return this.b[this.pos++];
  }

  /** Unsigned or signed LEB128; only its length matters for skipping, its value for counts. */
  leb(signed = false) {
    let result = 0;
    let shift = 0;
    let byte;
    do {
      byte = this.byte();
      if (shift < 35) result |= (byte & 0x7f) << shift;
      shift += 7;
    } while (byte & 0x80);
    if (signed && shift < 32 && byte & 0x40) result |= -1 << shift;
    return result >>> 0;
  }

  skip(n) {
    if (this.pos + n > this.end) throw new Error(`unexpected end of data at byte ${this.pos}`);
    this.pos += n;
  }

  name() {
    const n = this.leb();
    const s = new TextDecoder().decode(this.b.subarray(this.pos, this.pos + n));
    this.skip(n);
    return s;
  }
}

const MEMARG = (r) => {
  const align = r.leb();
  if (align & 0x40) r.leb(); // multi-memory: a memory index follows
  r.leb();
};

/** Immediates of the 0xFC (saturating truncation, bulk memory, tables) instructions. */
function skipFc(r, op) {
  if (op <= 7) return;
  const u32s = { 8: 1, 9: 1, 12: 2, 13: 1, 14: 2, 15: 1, 16: 1, 17: 1 }[op];
  const u8s = { 8: 1, 10: 2, 11: 1 }[op];
  if (u32s === undefined && u8s === undefined) throw new Error(`unknown instruction 0xFC ${op}`);
  for (let i = 0; i < (u32s ?? 0); i++) r.leb();
  r.skip(u8s ?? 0);
}

/** Immediates of the 0xFD (SIMD) instructions. */
function skipFd(r, op) {
  if (op <= 11 || op === 92 || op === 93) MEMARG(r);
  else if (op === 12 || op === 13) r.skip(16);
  else if (op >= 21 && op <= 34) r.skip(1);
  else if (op >= 84 && op <= 91) {
    MEMARG(r);
    r.skip(1);
  }
}

/** Decodes one function body; returns how many of its instructions are SIMD. */
function countBody(r) {
  for (let groups = r.leb(); groups > 0; groups--) {
    r.leb();
    r.byte();
  }
  let simd = 0;
  while (r.pos < r.end) {
    const op = r.byte();
    if (op === 0x02 || op === 0x03 || op === 0x04) {
      const t = r.b[r.pos];
      if (t === 0x40 || (t >= 0x6f && t <= 0x7f)) r.skip(1);
      else r.leb(true);
    } else if (op === 0x0c || op === 0x0d || op === 0x10 || (op >= 0x20 && op <= 0x26) || op === 0xd2) r.leb();
    else if (op === 0x0e) {
      for (let n = r.leb(); n >= 0; n--) r.leb();
    } else if (op === 0x11) {
      r.leb();
      r.leb();
    } else if (op === 0x1c) r.skip(r.leb());
    else if (op >= 0x28 && op <= 0x3e) MEMARG(r);
    else if (op === 0x3f || op === 0x40 || op === 0xd0) r.skip(1);
    else if (op === 0x41 || op === 0x42) r.leb(true);
    else if (op === 0x43) r.skip(4);
    else if (op === 0x44) r.skip(8);
    else if (op === 0xfc) skipFc(r, r.leb());
    else if (op === 0xfd) {
      skipFd(r, r.leb());
      simd++;
    } else if (op > 0xd2 || (op >= 0x06 && op <= 0x0a) || (op >= 0x12 && op <= 0x19) || (op >= 0x1d && op <= 0x1f) || (op >= 0x27 && op < 0x28)) {
      throw new Error(`instruction 0x${op.toString(16)} is not decoded here`);
    }
  }
  return simd;
}

/** `{ functions, simdInstructions, usesSimd, targetFeatures }` of the module in `bytes`. */
export function wasmSimdUse(bytes) {
  const r = new Reader(bytes);
  if (r.b[0] !== 0 || r.b[1] !== 0x61 || r.b[2] !== 0x73 || r.b[3] !== 0x6d) throw new Error('not a WebAssembly module');
  r.skip(8);
  let functions = 0;
  let simdInstructions = 0;
  let targetFeatures = null;
  while (r.pos < r.end) {
    const id = r.byte();
    const size = r.leb();
    const sectionEnd = r.pos + size;
    if (id === 0) {
      const sr = new Reader(bytes, r.pos, sectionEnd);
      if (sr.name() === 'target_features') {
        targetFeatures = [];
        for (let n = sr.leb(); n > 0; n--) {
          const prefix = String.fromCharCode(sr.byte());
          targetFeatures.push(prefix + sr.name());
        }
      }
    } else if (id === 10) {
      const cr = new Reader(bytes, r.pos, sectionEnd);
      for (let n = cr.leb(); n > 0; n--) {
        const bodySize = cr.leb();
        simdInstructions += countBody(new Reader(bytes, cr.pos, cr.pos + bodySize));
        cr.skip(bodySize);
        functions++;
      }
    }
    r.pos = sectionEnd;
  }
  return { functions, simdInstructions, usesSimd: simdInstructions > 0, targetFeatures };
}
