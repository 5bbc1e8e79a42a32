// The AudioWorkletGlobalScope has no TextDecoder/TextEncoder, but the wasm-bindgen glue creates
// both when it loads. This module must be imported before the glue. UTF-8 only, which is all the
// glue asks for.

class Utf8Decoder {
  constructor(label = 'utf-8') {
    if (String(label).toLowerCase().replace('-', '') !== 'utf8') {
      throw new RangeError(`TextDecoder polyfill: only utf-8 is supported, not '${label}'`);
    }
    this.encoding = 'utf-8';
  }

  decode(input) {
    if (input === undefined) return '';
    const bytes = input instanceof Uint8Array
      ? input
      : new Uint8Array(input.buffer ?? input, input.byteOffset ?? 0, input.byteLength);
    let out = '';
    let i = 0;
    while (i < bytes.length) {
      const b0 = bytes[i];
      let cp = 0xfffd;
      let len = 1;
      if (b0 < 0x80) {
        cp = b0;
      } else if (b0 >= 0xc2 && b0 < 0xe0 && isCont(bytes[i + 1])) {
        cp = ((b0 & 0x1f) << 6) | (bytes[i + 1] & 0x3f);
        len = 2;
      } else if (b0 >= 0xe0 && b0 < 0xf0 && isCont(bytes[i + 1]) && isCont(bytes[i + 2])) {
        cp = ((b0 & 0x0f) << 12) | ((bytes[i + 1] & 0x3f) << 6) | (bytes[i + 2] & 0x3f);
        len = 3;
        if (cp < 0x800 || (cp >= 0xd800 && cp < 0xe000)) cp = 0xfffd;
      } else if (b0 >= 0xf0 && b0 < 0xf5 && isCont(bytes[i + 1]) && isCont(bytes[i + 2]) && isCont(bytes[i + 3])) {
        cp = ((b0 & 0x07) << 18) | ((bytes[i + 1] & 0x3f) << 12) | ((bytes[i + 2] & 0x3f) << 6) | (bytes[i + 3] & 0x3f);
        len = 4;
        if (cp < 0x10000 || cp > 0x10ffff) cp = 0xfffd;
      }
      out += String.fromCodePoint(cp);
      i += len;
    }
    return out;
  }
}

function isCont(b) {
  return b !== undefined && (b & 0xc0) === 0x80;
}

class Utf8Encoder {
  get encoding() {
    return 'utf-8';
  }

  encode(text = '') {
    const bytes = new Uint8Array(String(text).length * 3);
    const { written } = this.encodeInto(text, bytes);
    return bytes.slice(0, written);
  }

  encodeInto(text, dest) {
    const str = String(text);
    let read = 0;
    let written = 0;
    for (const ch of str) {
      const cp = ch.codePointAt(0);
      const need = cp < 0x80 ? 1 : cp < 0x800 ? 2 : cp < 0x10000 ? 3 : 4;
      if (written + need > dest.length) break;
      if (need === 1) {
        dest[written] = cp;
      } else if (need === 2) {
        dest[written] = 0xc0 | (cp >> 6);
        dest[written + 1] = 0x80 | (cp & 0x3f);
      } else if (need === 3) {
        // Lone surrogates encode as U+FFFD, as the real TextEncoder does.
        const c = cp >= 0xd800 && cp < 0xe000 ? 0xfffd : cp;
        dest[written] = 0xe0 | (c >> 12);
        dest[written + 1] = 0x80 | ((c >> 6) & 0x3f);
        dest[written + 2] = 0x80 | (c & 0x3f);
      } else {
        dest[written] = 0xf0 | (cp >> 18);
        dest[written + 1] = 0x80 | ((cp >> 12) & 0x3f);
        dest[written + 2] = 0x80 | ((cp >> 6) & 0x3f);
        dest[written + 3] = 0x80 | (cp & 0x3f);
      }
      written += need;
      read += ch.length;
    }
    return { read, written };
  }
}

if (typeof globalThis.TextDecoder === 'undefined') globalThis.TextDecoder = Utf8Decoder;
if (typeof globalThis.TextEncoder === 'undefined') globalThis.TextEncoder = Utf8Encoder;
