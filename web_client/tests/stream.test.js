import { describe, expect, it } from 'vitest';
import { FRAME_HEADER_BYTES, PatchSet, StreamFrameParser } from '../src/stream/StreamFrameParser.js';
import { JobStream } from '../src/stream/JobStream.js';
import { decodeDraco } from '../src/draco/dracoDecode.js';
import { PAYLOAD_DECODE_REQUEST, mapPayloadAttributes, splitPayloadByPatch } from '../src/morph/MorphPatches.js';
import { bezier3 } from '../src/morph/bezier.js';
import { decoderModule, encodeMesh } from './support/draco.js';

function header( bytes ) {

	return new DataView( bytes.buffer, bytes.byteOffset, 24 );

}

describe( 'StreamFrameParser', () => {

	const parser = new StreamFrameParser();

	it( 'reads the 24-byte little-endian envelope of proto/stream-frames.md', () => {

		const payload = new Uint8Array( [ 9, 8, 7, 6, 5 ] );
		const frame = StreamFrameParser.encode( { patch: 3, patchesTotal: 8, revision: 2 }, payload );
		expect( frame.byteLength ).toBe( 24 + 5 );
		// byte layout, written out
		expect( Array.from( frame.slice( 0, 4 ) ) ).toEqual( [ 0x50, 0x4d, 0x50, 0x46 ] ); // "PMPF"
		const v = header( frame );
		expect( v.getUint16( 4, true ) ).toBe( 1 );
		expect( v.getUint16( 6, true ) ).toBe( 1 );
		expect( v.getUint32( 8, true ) ).toBe( 3 );
		expect( v.getUint32( 12, true ) ).toBe( 8 );
		expect( v.getUint32( 16, true ) ).toBe( 2 );
		expect( v.getUint32( 20, true ) ).toBe( 5 );
		const f = parser.parse( frame.buffer );
		expect( f ).toMatchObject( { version: 1, kind: 1, patch: 3, patchesTotal: 8, revision: 2, payloadBytes: 5 } );
		expect( Array.from( f.payload ) ).toEqual( [ 9, 8, 7, 6, 5 ] );

	} );

	it( 'parses a hand-built frame byte by byte', () => {

		const bytes = new Uint8Array( [
			0x50, 0x4d, 0x50, 0x46, // magic
			1, 0, 1, 0, // version 1, kind 1
			0x10, 0x01, 0, 0, // patch 272
			0x20, 0x03, 0, 0, // patches_total 800
			7, 0, 0, 0, // revision 7
			2, 0, 0, 0, // payload 2 bytes
			0xaa, 0xbb,
		] );
		const f = parser.parse( bytes );
		expect( f.patch ).toBe( 272 );
		expect( f.patchesTotal ).toBe( 800 );
		expect( f.revision ).toBe( 7 );
		expect( Array.from( f.payload ) ).toEqual( [ 0xaa, 0xbb ] );

	} );

	it( 'refuses bad magic, versions and lengths', () => {

		const good = StreamFrameParser.encode( { patch: 0, patchesTotal: 1 }, new Uint8Array( 4 ) );
		const badMagic = good.slice();
		badMagic[ 0 ] = 0x51;
		expect( () => parser.parse( badMagic ) ).toThrow( /StreamFrameParser: bad magic/ );
		const badVersion = good.slice();
		badVersion[ 4 ] = 2;
		expect( () => parser.parse( badVersion ) ).toThrow( /unsupported frame version 2/ );
		expect( () => parser.parse( good.slice( 0, good.length - 1 ) ) ).toThrow( /header says 28/ );
		expect( () => parser.parse( good.slice( 0, 10 ) ) ).toThrow( /shorter than the 24-byte header/ );
		const longer = new Uint8Array( good.length + 1 );
		longer.set( good );
		expect( () => parser.parse( longer ) ).toThrow( /is 29 bytes/ );

	} );

	it( 'reads result.drc: frames back to back, and refuses a truncated one', () => {

		const a = StreamFrameParser.encode( { patch: 0, patchesTotal: 3 }, new Uint8Array( [ 1, 2, 3 ] ) );
		const b = StreamFrameParser.encode( { patch: 1, patchesTotal: 3, kind: 9 }, new Uint8Array( [ 4 ] ) );
		const c = StreamFrameParser.encode( { patch: 2, patchesTotal: 3 }, new Uint8Array( 0 ) );
		const all = new Uint8Array( a.length + b.length + c.length );
		all.set( a, 0 );
		all.set( b, a.length );
		all.set( c, a.length + b.length );
		const frames = parser.parseAll( all );
		expect( frames.map( ( f ) => [ f.patch, f.kind, f.payloadBytes ] ) ).toEqual( [ [ 0, 1, 3 ], [ 1, 9, 1 ], [ 2, 1, 0 ] ] );
		expect( Array.from( frames[ 0 ].payload ) ).toEqual( [ 1, 2, 3 ] );
		expect( () => parser.parseAll( all.slice( 0, all.length - FRAME_HEADER_BYTES + 4 ) ) ).toThrow( /shorter than|runs past/ );

	} );

	it( 'PatchSet keeps the newest revision and skips unknown kinds', () => {

		const set = new PatchSet();
		const frame = ( patch, revision, kind = 1 ) => ( { patch, revision, kind, patchesTotal: 2 } );
		expect( set.accept( frame( 0, 1 ) ) ).toBe( true );
		expect( set.accept( frame( 0, 0 ) ) ).toBe( false );
		expect( set.accept( frame( 0, 2 ) ) ).toBe( true );
		expect( set.accept( frame( 1, 0, 5 ) ) ).toBe( false );
		expect( set.complete ).toBe( false );
		expect( set.accept( frame( 1, 0 ) ) ).toBe( true );
		expect( set.complete ).toBe( true );
		expect( set.patches.get( 0 ).revision ).toBe( 2 );

	} );

	it( 'PatchSet counts every patch of a batched frame', () => {

		const set = new PatchSet();
		// a preview batch of patches 0-2 (revision 0), a big patch 3 alone, then the final frames
		expect( set.accept( { patch: 0, patches: [ 0, 1, 2 ], revision: 0, kind: 1, patchesTotal: 5 } ) ).toBe( true );
		expect( set.accept( { patch: 3, patches: [ 3 ], revision: 0, kind: 1, patchesTotal: 5 } ) ).toBe( true );
		expect( set.complete ).toBe( false );
		expect( set.accept( { patch: 0, patches: [ 0, 1, 2 ], revision: 1, kind: 1, patchesTotal: 5 } ) ).toBe( true );
		expect( set.accept( { patch: 3, patches: [ 3, 4 ], revision: 1, kind: 1, patchesTotal: 5 } ) ).toBe( true );
		expect( set.complete ).toBe( true );
		expect( [ ...set.patches.values() ].every( ( f ) => f.revision === 1 ) ).toBe( true );
		expect( set.accept( { patch: 0, patches: [ 0, 1, 2 ], revision: 0, kind: 1, patchesTotal: 5 } ) ).toBe( false );

	} );

} );

describe( 'JobStream', () => {

	it( 'dispatches events and pairs each frame with its patch event', () => {

		const stream = new JobStream( 'ws://x' );
		const seen = [];
		for ( const t of [ 'hello', 'progress', 'patch', 'frame', 'done', 'error' ] ) stream.on( t, ( v ) => seen.push( [ t, v ] ) );
		stream.handleMessage( JSON.stringify( { type: 'hello', job: { id: 'j' }, replay: 0 } ) );
		stream.handleMessage( JSON.stringify( { type: 'progress', stage: 'overlay', progress: 0.5 } ) );
		stream.handleMessage( JSON.stringify( { type: 'patch', patch: 1, patches_total: 2, revision: 0, bytes: 26, replay: false } ) );
		stream.handleMessage( StreamFrameParser.encode( { patch: 1, patchesTotal: 2 }, new Uint8Array( 2 ) ).buffer );
		stream.handleMessage( JSON.stringify( { type: 'patch', patch: 0, patches_total: 2, revision: 0, bytes: 26, replay: false } ) );
		stream.handleMessage( StreamFrameParser.encode( { patch: 1, patchesTotal: 2 }, new Uint8Array( 2 ) ).buffer );
		stream.handleMessage( 'not json' );
		stream.handleMessage( JSON.stringify( { type: 'future-event' } ) );
		stream.handleMessage( JSON.stringify( { type: 'done', job: { id: 'j', state: 'done' } } ) );
		expect( seen.map( ( s ) => s[ 0 ] ) ).toEqual( [ 'hello', 'progress', 'patch', 'frame', 'patch', 'error', 'frame', 'error', 'done' ] );
		expect( seen[ 5 ][ 1 ].message ).toMatch( /JobStream: frame of patch 1 .* announced patch 0/ );
		expect( seen[ 3 ][ 1 ].patches ).toEqual( [ 1 ] ); // an event without `patches` (older servers)
		expect( stream.finished ).toBe( true );

	} );

	it( 'gives a batched frame the patches its event names', () => {

		const stream = new JobStream( 'ws://x' );
		const frames = [];
		stream.on( 'frame', ( f ) => frames.push( f ) ).on( 'error', ( e ) => {

			throw e;

		} );
		stream.handleMessage( JSON.stringify( { type: 'patch', patch: 2, patches: [ 2, 3, 4 ], patches_total: 5, revision: 1, bytes: 26, replay: true } ) );
		stream.handleMessage( StreamFrameParser.encode( { patch: 2, patchesTotal: 5, revision: 1 }, new Uint8Array( 2 ) ).buffer );
		expect( frames.length ).toBe( 1 );
		expect( frames[ 0 ].patches ).toEqual( [ 2, 3, 4 ] );
		expect( frames[ 0 ].patch ).toBe( 2 );

	} );

} );

describe( 'JobStream follow streams (revisions on an open socket)', () => {

	// A WebSocket stand-in: records the URL and lets the test close it like the server would.
	class FakeSocket {

		constructor( url ) {

			this.url = url;
			this.closedWith = null;
			FakeSocket.last = this;

		}

		close( code ) {

			this.closedWith = code;
			this.onclose( { code, reason: '' } );

		}

	}

	const text = ( stream, event ) => stream.handleMessage( JSON.stringify( event ) );
	const frame = ( stream, patches, revision, replay = false ) => {

		const bytes = StreamFrameParser.encode( { patch: patches[ 0 ], patchesTotal: 3, revision }, new Uint8Array( [ revision, patches[ 0 ] ] ) );
		text( stream, { type: 'patch', patch: patches[ 0 ], patches, patches_total: 3, revision, bytes: bytes.byteLength, replay } );
		stream.handleMessage( bytes.buffer );

	};

	it( 'asks for follow=true, keeping the other query parameters; follow: false is the plain stream', () => {

		const s = new JobStream( 'ws://h:1/api/v1/jobs/ab/stream?access_token=t%20k', { WebSocketImpl: FakeSocket } ).open();
		expect( FakeSocket.last.url ).toBe( 'ws://h:1/api/v1/jobs/ab/stream?access_token=t%20k&follow=true' );
		expect( s.socket ).toBe( FakeSocket.last );
		new JobStream( 'ws://h/api/v1/jobs/ab/stream', { WebSocketImpl: FakeSocket } ).open();
		expect( FakeSocket.last.url ).toBe( 'ws://h/api/v1/jobs/ab/stream?follow=true' );
		expect( JobStream.followUrl( 'ws://h/s?follow=0&x=1' ) ).toBe( 'ws://h/s?x=1&follow=true' );
		new JobStream( 'ws://h/api/v1/jobs/ab/stream?access_token=k', { WebSocketImpl: FakeSocket, follow: false } ).open();
		expect( FakeSocket.last.url ).toBe( 'ws://h/api/v1/jobs/ab/stream?access_token=k' );

	} );

	it( 'takes the frames of revisions 2 and 3 after done; the newest revision per patch wins', () => {

		const stream = new JobStream( 'ws://x/stream', { WebSocketImpl: FakeSocket } ).open();
		const seen = [];
		const set = new PatchSet();
		for ( const t of [ 'hello', 'patch', 'done', 'revision', 'error', 'close' ] ) stream.on( t, ( v ) => seen.push( t ) );
		stream.on( 'frame', ( f ) => {

			seen.push( 'frame' );
			set.accept( f );

		} );
		text( stream, { type: 'hello', job: { id: 'j', revision: 0 }, replay: 0, follow: true } );
		expect( stream.followed ).toBe( true );
		frame( stream, [ 0, 1 ], 1 );
		frame( stream, [ 2 ], 1 );
		text( stream, { type: 'done', job: { id: 'j', state: 'done', revision: 1 } } );
		expect( stream.finished ).toBe( true );
		expect( set.complete ).toBe( true );
		// a trajectory update: the same batches with revision 2, then the `revision` event
		frame( stream, [ 0, 1 ], 2 );
		frame( stream, [ 2 ], 2 );
		text( stream, { type: 'revision', revision: 2, frames: 2, job: { id: 'j', state: 'done', revision: 2 } } );
		expect( stream.revision ).toBe( 2 );
		expect( [ 0, 1, 2 ].map( ( p ) => set.patches.get( p ).revision ) ).toEqual( [ 2, 2, 2 ] );
		expect( Array.from( set.patches.get( 1 ).payload ) ).toEqual( [ 2, 0 ] ); // the batch's frame, revision 2
		// and another one on the same socket; a stale frame (revision 1) does not replace it
		frame( stream, [ 0, 1 ], 3 );
		frame( stream, [ 2 ], 3 );
		text( stream, { type: 'revision', revision: 3, frames: 2, job: { id: 'j', state: 'done', revision: 3 } } );
		frame( stream, [ 2 ], 1 );
		expect( [ 0, 1, 2 ].map( ( p ) => set.patches.get( p ).revision ) ).toEqual( [ 3, 3, 3 ] );
		expect( stream.revision ).toBe( 3 );
		// the client closes it: no error
		stream.close();
		expect( FakeSocket.last.closedWith ).toBe( 1000 );
		expect( seen.filter( ( t ) => t === 'error' ) ).toEqual( [] );
		expect( seen.filter( ( t ) => t !== 'patch' && t !== 'frame' ) ).toEqual( [ 'hello', 'done', 'revision', 'revision', 'close' ] );
		expect( seen.filter( ( t ) => t === 'frame' ).length ).toBe( 7 );

	} );

	it( 'reports a follow stream that the server drops after done (1008), not a plain close', () => {

		const errors = [];
		const follow = new JobStream( 'ws://x/stream', { WebSocketImpl: FakeSocket } ).open();
		follow.on( 'error', ( e ) => errors.push( e.message ) );
		text( follow, { type: 'hello', job: { id: 'j' }, replay: 0, follow: true } );
		text( follow, { type: 'done', job: { id: 'j', state: 'done' } } );
		FakeSocket.last.onclose( { code: 1008, reason: 'send queue over 1024 bytes: client too slow' } );
		expect( errors ).toEqual( [ 'JobStream: follow stream closed by the server, later revisions are not received (code 1008, send queue over 1024 bytes: client too slow)' ] );

		// an older server (no `follow` in hello) closes after done with 1000: nothing to report
		const old = new JobStream( 'ws://x/stream', { WebSocketImpl: FakeSocket } ).open();
		old.on( 'error', ( e ) => errors.push( e.message ) );
		text( old, { type: 'hello', job: { id: 'j' }, replay: 0 } );
		text( old, { type: 'done', job: { id: 'j', state: 'done' } } );
		FakeSocket.last.onclose( { code: 1000, reason: '' } );
		expect( old.followed ).toBe( false );
		expect( errors.length ).toBe( 1 );

	} );

} );

describe( 'Draco patch payloads', () => {

	// A unit square split into two triangles, moving to a raised, shifted square.
	const faces = new Uint32Array( [ 0, 1, 2, 0, 2, 3 ] );
	const pa = new Float32Array( [ 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0 ] );
	const pb = new Float32Array( [ 0.5, 0, 2, 1.5, 0, 2, 1.5, 1, 2, 0.5, 1, 2 ] );
	const c1 = pa.map( ( v, i ) => v + ( pb[ i ] - v ) / 3 + ( i % 3 === 1 ? 0.25 : 0 ) );
	const c2 = pa.map( ( v, i ) => v + 2 * ( pb[ i ] - v ) / 3 );
	const timing = new Float32Array( [ 0, 1, 0, 1, 0.2, 0.8, 0, 1 ] );

	it( 'round-trips through draco3d: frame -> parser -> decoder -> shader attributes', async () => {

		const payload = await encodeMesh( faces, {
			position_a: { array: pa, itemSize: 3 },
			control_1: { array: c1, itemSize: 3 },
			control_2: { array: c2, itemSize: 3 },
			position_b: { array: pb, itemSize: 3 },
			timing: { array: timing, itemSize: 2 },
			vertex_id: { array: new Uint32Array( [ 40, 41, 42, 43 ] ), itemSize: 1 },
		} );
		const frame = new StreamFrameParser().parse( StreamFrameParser.encode( { patch: 4, patchesTotal: 5, revision: 1 }, payload ) );
		const draco = await decoderModule();
		const decoded = decodeDraco( draco, frame.payload, PAYLOAD_DECODE_REQUEST );
		expect( decoded.vertexCount ).toBe( 4 );
		expect( decoded.faceCount ).toBe( 2 );
		const mapped = mapPayloadAttributes( decoded, frame.patch );
		expect( Array.from( mapped.attributes.position.array ) ).toEqual( Array.from( pa ) );
		expect( Array.from( mapped.attributes.positionB.array ) ).toEqual( Array.from( pb ) );
		for ( let i = 0; i < c1.length; i ++ ) expect( mapped.attributes.control1.array[ i ] ).toBeCloseTo( c1[ i ], 6 );
		expect( Array.from( mapped.attributes.timing.array ) ).toEqual( Array.from( timing ) );
		expect( mapped.attributes.vertexId.array ).toBeInstanceOf( Uint32Array );
		expect( Array.from( mapped.attributes.vertexId.array ) ).toEqual( [ 40, 41, 42, 43 ] );
		expect( Array.from( decoded.index ) ).toEqual( Array.from( faces ) );
		// The Bezier at t = 0 and t = 1 lands on A and B for every decoded vertex.
		const at = ( arr, v ) => [ arr[ 3 * v ], arr[ 3 * v + 1 ], arr[ 3 * v + 2 ] ];
		const m = mapped.attributes;
		for ( let v = 0; v < 4; v ++ ) {

			expect( bezier3( at( m.position.array, v ), at( m.control1.array, v ), at( m.control2.array, v ), at( m.positionB.array, v ), 0 ) ).toEqual( at( pa, v ) );
			const end = bezier3( at( m.position.array, v ), at( m.control1.array, v ), at( m.control2.array, v ), at( m.positionB.array, v ), 1 );
			for ( let k = 0; k < 3; k ++ ) expect( end[ k ] ).toBeCloseTo( pb[ 3 * v + k ], 6 );

		}

	} );

	it( 'rebuilds the control points from their offsets to the straight line (format 2)', async () => {

		const o1 = c1.map( ( v, i ) => v - ( 2 * pa[ i ] + pb[ i ] ) / 3 );
		const o2 = c2.map( ( v, i ) => v - ( pa[ i ] + 2 * pb[ i ] ) / 3 );
		const payload = await encodeMesh( faces, {
			position_a: { array: pa, itemSize: 3 },
			control_1_offset: { array: o1, itemSize: 3 },
			control_2_offset: { array: o2, itemSize: 3 },
			position_b: { array: pb, itemSize: 3 },
		} );
		const draco = await decoderModule();
		const mapped = mapPayloadAttributes( decodeDraco( draco, payload, PAYLOAD_DECODE_REQUEST ), 3 );
		for ( let i = 0; i < c1.length; i ++ ) {

			expect( mapped.attributes.control1.array[ i ] ).toBeCloseTo( c1[ i ], 6 );
			expect( mapped.attributes.control2.array[ i ] ).toBeCloseTo( c2[ i ], 6 );

		}

	} );

	it( 'splits a payload of several patches by patch_id', async () => {

		// Two patches of two triangles each: points 0-3 belong to patch 5, points 4-7 to patch 2.
		const f2 = new Uint32Array( [ 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7 ] );
		const p8 = new Float32Array( [ ...pa, ...pa.map( ( v ) => v + 3 ) ] );
		const q8 = new Float32Array( [ ...pb, ...pb.map( ( v ) => v + 3 ) ] );
		const payload = await encodeMesh( f2, {
			position_a: { array: p8, itemSize: 3 },
			control_1_offset: { array: new Float32Array( 24 ), itemSize: 3 },
			control_2_offset: { array: new Float32Array( 24 ), itemSize: 3 },
			position_b: { array: q8, itemSize: 3 },
			vertex_id: { array: new Uint32Array( [ 10, 11, 12, 13, 20, 21, 22, 23 ] ), itemSize: 1 },
			patch_id: { array: new Uint32Array( [ 5, 5, 5, 5, 2, 2, 2, 2 ] ), itemSize: 1 },
		} );
		const draco = await decoderModule();
		const parts = splitPayloadByPatch( decodeDraco( draco, payload, PAYLOAD_DECODE_REQUEST ), 5 );
		expect( parts.map( ( p ) => p.patch ) ).toEqual( [ 2, 5 ] );
		for ( const { patch, decoded } of parts ) {

			expect( decoded.faceCount ).toBe( 2 );
			const m = mapPayloadAttributes( decoded, patch );
			expect( Array.from( m.attributes.vertexId.array ).sort() ).toEqual( patch === 5 ? [ 10, 11, 12, 13 ] : [ 20, 21, 22, 23 ] );
			for ( const v of decoded.index ) expect( v ).toBeLessThan( 4 );
			// straight-line controls: P1 = (2 P0 + P3) / 3
			for ( let i = 0; i < 12; i ++ ) expect( m.attributes.control1.array[ i ] ).toBeCloseTo( ( 2 * m.attributes.position.array[ i ] + m.attributes.positionB.array[ i ] ) / 3, 5 );

		}

		// Without patch_id the payload is the frame's one patch.
		const one = { index: new Uint32Array( 3 ), attributes: [], vertexCount: 3, faceCount: 1 };
		expect( splitPayloadByPatch( one, 7 ) ).toEqual( [ { patch: 7, decoded: one } ] );

	} );

	it( 'keeps quantized positions within the quantization error', async () => {

		const payload = await encodeMesh( faces, { position_a: { array: pa, itemSize: 3 }, control_1: { array: c1, itemSize: 3 }, control_2: { array: c2, itemSize: 3 }, position_b: { array: pb, itemSize: 3 } }, { quantizationBits: 11, sequential: false } );
		const draco = await decoderModule();
		const mapped = mapPayloadAttributes( decodeDraco( draco, payload, { byMetadata: true } ) );
		// edgebreaker may reorder vertices: compare as sets of A->B pairs
		const pairs = ( a, b ) => Array.from( { length: a.length / 3 }, ( _, v ) => [ ...a.slice( 3 * v, 3 * v + 3 ), ...b.slice( 3 * v, 3 * v + 3 ) ] );
		const got = pairs( mapped.attributes.position.array, mapped.attributes.positionB.array );
		const want = pairs( pa, pb );
		const step = 2.0 / ( 1 << 11 );
		for ( const w of want ) expect( got.some( ( g ) => g.every( ( x, k ) => Math.abs( x - w[ k ] ) <= step ) ) ).toBe( true );

	} );

	it( 'names the missing attribute', async () => {

		const payload = await encodeMesh( faces, { position_a: { array: pa, itemSize: 3 }, position_b: { array: pb, itemSize: 3 } } );
		const draco = await decoderModule();
		const decoded = decodeDraco( draco, payload, { byMetadata: true } );
		expect( () => mapPayloadAttributes( decoded, 7 ) ).toThrow( /MorphPatches: patch 7 has no control_1 attribute \(got position_a, position_b\)/ );

	} );

	it( 'refuses bytes that are not Draco', async () => {

		const draco = await decoderModule();
		expect( () => decodeDraco( draco, new Uint8Array( [ 1, 2, 3, 4, 5, 6, 7, 8, 9, 10 ] ) ) ).toThrow( /dracoDecode/ );

	} );

} );
