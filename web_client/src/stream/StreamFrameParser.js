// Binary frames of WS /api/v1/jobs/{id}/stream and of result.drc (proto/stream-frames.md):
//
//   offset size field
//   0      4    magic "PMPF"
//   4      2    version (1)
//   6      2    kind (1 = Draco patch; unknown kinds are skipped)
//   8      4    patch
//   12     4    patches_total
//   16     4    revision
//   20     4    payload_bytes
//   24     ...  payload (a Draco buffer)
// All little-endian.

export const FRAME_MAGIC = 0x46504d50; // 'PMPF' read as a little-endian u32
export const FRAME_HEADER_BYTES = 24;
export const FRAME_VERSION = 1;
export const FRAME_KIND_DRACO_PATCH = 1;

const PREFIX = 'StreamFrameParser: ';

export class StreamFrameParser {

	constructor() {

		this.acceptVersions = [ FRAME_VERSION ];

	}

	/** Reads the 24-byte header at byteOffset of an ArrayBuffer / view; throws on a bad header. */
	parseHeader( data, byteOffset = 0 ) {

		const { buffer, offset, length } = _bytes( data );
		const at = offset + byteOffset;
		if ( length - byteOffset < FRAME_HEADER_BYTES ) {

			throw new Error( PREFIX + 'frame of ' + ( length - byteOffset ) + ' bytes is shorter than the ' + FRAME_HEADER_BYTES + '-byte header' );

		}

		const view = new DataView( buffer, at, FRAME_HEADER_BYTES );
		const magic = view.getUint32( 0, true );
		if ( magic !== FRAME_MAGIC ) {

			const text = String.fromCharCode( view.getUint8( 0 ), view.getUint8( 1 ), view.getUint8( 2 ), view.getUint8( 3 ) );
			throw new Error( PREFIX + 'bad magic ' + JSON.stringify( text ) + ' at byte ' + byteOffset + ' (expected "PMPF")' );

		}

		const version = view.getUint16( 4, true );
		if ( ! this.acceptVersions.includes( version ) ) throw new Error( PREFIX + 'unsupported frame version ' + version + ' at byte ' + byteOffset );
		return {
			version,
			kind: view.getUint16( 6, true ),
			patch: view.getUint32( 8, true ),
			patchesTotal: view.getUint32( 12, true ),
			revision: view.getUint32( 16, true ),
			payloadBytes: view.getUint32( 20, true ),
		};

	}

	/**
	 * One WebSocket binary message: exactly one frame. Returns
	 * { kind, patch, patchesTotal, revision, payload: Uint8Array } (payload is a view, not a copy).
	 */
	parse( data ) {

		const { buffer, offset, length } = _bytes( data );
		const header = this.parseHeader( data, 0 );
		if ( length !== FRAME_HEADER_BYTES + header.payloadBytes ) {

			throw new Error( PREFIX + 'frame of patch ' + header.patch + ' is ' + length + ' bytes, header says ' + ( FRAME_HEADER_BYTES + header.payloadBytes ) );

		}

		return { ...header, payload: new Uint8Array( buffer, offset + FRAME_HEADER_BYTES, header.payloadBytes ) };

	}

	/** result.drc: frames back to back. Returns every frame (of every kind) in order. */
	parseAll( data ) {

		const { buffer, offset, length } = _bytes( data );
		const frames = [];
		let at = 0;
		while ( at < length ) {

			const header = this.parseHeader( data, at );
			const end = at + FRAME_HEADER_BYTES + header.payloadBytes;
			if ( end > length ) throw new Error( PREFIX + 'frame of patch ' + header.patch + ' at byte ' + at + ' runs past the end (' + end + ' > ' + length + ')' );
			frames.push( { ...header, payload: new Uint8Array( buffer, offset + at + FRAME_HEADER_BYTES, header.payloadBytes ) } );
			at = end;

		}

		return frames;

	}

	/** Builds a frame (used by tests and tools). */
	static encode( { kind = FRAME_KIND_DRACO_PATCH, patch, patchesTotal, revision = 0, version = FRAME_VERSION }, payload ) {

		const bytes = payload instanceof Uint8Array ? payload : new Uint8Array( payload );
		const out = new Uint8Array( FRAME_HEADER_BYTES + bytes.byteLength );
		const view = new DataView( out.buffer );
		view.setUint32( 0, FRAME_MAGIC, true );
		view.setUint16( 4, version, true );
		view.setUint16( 6, kind, true );
		view.setUint32( 8, patch, true );
		view.setUint32( 12, patchesTotal, true );
		view.setUint32( 16, revision, true );
		view.setUint32( 20, bytes.byteLength, true );
		out.set( bytes, FRAME_HEADER_BYTES );
		return out;

	}

}

function _bytes( data ) {

	if ( data instanceof ArrayBuffer ) return { buffer: data, offset: 0, length: data.byteLength };
	if ( ArrayBuffer.isView( data ) ) return { buffer: data.buffer, offset: data.byteOffset, length: data.byteLength };
	throw new Error( PREFIX + 'expected an ArrayBuffer or a typed array' );

}

/**
 * Keeps the newest revision of every patch: a frame with a higher revision replaces the old one,
 * an older or equal one is ignored. A batched frame (frame.patches, from its `patch` event: several
 * patches in one payload) counts for each of its patches. accept() returns true when the frame was
 * taken for at least one patch.
 */
export class PatchSet {

	constructor() {

		this.patches = new Map(); // patch -> frame
		this.total = null;

	}

	accept( frame ) {

		if ( frame.kind !== FRAME_KIND_DRACO_PATCH ) return false;
		this.total = frame.patchesTotal;
		let taken = false;
		for ( const patch of ( frame.patches && frame.patches.length ? frame.patches : [ frame.patch ] ) ) {

			const old = this.patches.get( patch );
			if ( old && old.revision > frame.revision ) continue;
			this.patches.set( patch, frame );
			taken = true;

		}

		return taken;

	}

	get complete() {

		return this.total !== null && this.patches.size === this.total;

	}

	clear() {

		this.patches.clear();
		this.total = null;

	}

}
