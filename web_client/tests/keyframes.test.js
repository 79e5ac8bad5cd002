// Stream payload format 3 (keyframes, proto/stream-frames.md): decoding through draco3d, the
// evaluation at key times and between them, the normals, and the patches the morph view keeps.

import { describe, expect, it } from 'vitest';
import { Vector3 } from 'three';
import { decodeDraco } from '../src/draco/dracoDecode.js';
import { KEYFRAME_GLSL } from '../src/morph/MorphMaterial.js';
import { MorphPatches, PAYLOAD_DECODE_REQUEST, mapPayloadAttributes, payloadFormat, splitPayloadByPatch } from '../src/morph/MorphPatches.js';
import {
	evaluateKeyframeNormals, evaluateKeyframePositions, gatherKeyOffset, keyPositions, keyframeMotionBox, keyframeSegment, rotateByVector,
} from '../src/morph/keyframes.js';
import { decoderModule, encodeMesh } from './support/draco.js';

// A square of 4 points (2 triangles) turning half a turn about the z axis while it rises: key k is
// the A shape turned by k pi / (K - 1) about z and raised by k / (K - 1), so the keys leave the
// straight line (which goes through the centre) by a lot. Each normal turns with the points.
const K = 5;
const faces = new Uint32Array( [ 0, 1, 2, 0, 2, 3 ] );
const pa = new Float32Array( [ 1, 0, 0, 2, 0, 0, 2, 1, 0, 1, 1, 0 ] );
const na = new Float32Array( [ 1, 0, 0, 0, 1, 0, 0.6, 0.8, 0, 0, 0.6, 0.8 ] );
const turn = ( p, angle, lift ) => [ Math.cos( angle ) * p[ 0 ] - Math.sin( angle ) * p[ 1 ], Math.sin( angle ) * p[ 0 ] + Math.cos( angle ) * p[ 1 ], p[ 2 ] + lift ];
const at = ( arr, v ) => [ arr[ 3 * v ], arr[ 3 * v + 1 ], arr[ 3 * v + 2 ] ];
const keys = Array.from( { length: K }, ( _, k ) => new Float32Array( [ 0, 1, 2, 3 ].flatMap( ( v ) => turn( at( pa, v ), k * Math.PI / ( K - 1 ), k / ( K - 1 ) ) ) ) );
const pb = keys[ K - 1 ];
const nb = new Float32Array( [ 0, 1, 2, 3 ].flatMap( ( v ) => turn( at( na, v ), Math.PI, 0 ) ) );
const rotation = new Float32Array( [ 0, 1, 2, 3 ].flatMap( () => [ 0, 0, Math.PI ] ) );
// key_offsets: for k = 1 .. K-2, key_k - ((1 - s_k) P0 + s_k P3), interleaved per vertex
const offsets = new Float32Array( 4 * 3 * ( K - 2 ) );
for ( let v = 0; v < 4; v ++ ) {

	for ( let k = 1; k <= K - 2; k ++ ) {

		const s = k / ( K - 1 );
		for ( let c = 0; c < 3; c ++ ) offsets[ v * 3 * ( K - 2 ) + 3 * ( k - 1 ) + c ] = keys[ k ][ 3 * v + c ] - ( ( 1 - s ) * pa[ 3 * v + c ] + s * pb[ 3 * v + c ] );

	}

}

const expectClose = ( got, want, digits = 5 ) => {

	expect( got.length ).toBe( want.length );
	for ( let i = 0; i < want.length; i ++ ) expect( got[ i ] ).toBeCloseTo( want[ i ], digits );

};

async function payload( { keyframes = K, extra = {}, metadata = { generator: 'polymorph', polymorph_format: 3, keyframes, patch: 0 } } = {} ) {

	return encodeMesh( faces, {
		position_a: { array: pa, itemSize: 3 },
		position_b: { array: pb, itemSize: 3 },
		...( keyframes > 2 ? { key_offsets: { array: offsets, itemSize: 3 * ( K - 2 ) } } : {} ),
		rotation: { array: rotation, itemSize: 3 },
		normal_a: { array: na, itemSize: 3 },
		normal_b: { array: nb, itemSize: 3 },
		vertex_id: { array: new Uint32Array( [ 7, 8, 9, 10 ] ), itemSize: 1 },
		...extra,
	}, { metadata } );

}

async function decoded( options ) {

	return decodeDraco( await decoderModule(), await payload( options ), PAYLOAD_DECODE_REQUEST );

}

describe( 'keyframe evaluation', () => {

	it( 'finds the segment of t: key times are their key, the last segment ends at t = 1', () => {

		expect( keyframeSegment( 0, 5 ) ).toEqual( { k: 0, u: 0 } );
		expect( keyframeSegment( 1, 5 ) ).toEqual( { k: 3, u: 1 } );
		expect( keyframeSegment( 0.5, 5 ) ).toEqual( { k: 2, u: 0 } );
		expect( keyframeSegment( 0.3, 5 ) ).toEqual( { k: 1, u: expect.closeTo( 0.2, 12 ) } );
		// 3 / 7 * 7 is 2.9999999999999996 in doubles: still key 3
		expect( keyframeSegment( 3 / 7, 8 ) ).toEqual( { k: 3, u: 0 } );
		expect( keyframeSegment( - 0.2, 5 ) ).toEqual( { k: 0, u: 0 } );
		expect( keyframeSegment( 0.4, 2 ) ).toEqual( { k: 0, u: 0.4 } );
		expect( () => keyframeSegment( 0.5, 1 ) ).toThrow( /at least 2 keyframes/ );

	} );

	it( 'lands exactly on every key at its time, and half way between two keys at the midpoints', () => {

		for ( let k = 0; k < K; k ++ ) {

			expectClose( evaluateKeyframePositions( pa, pb, offsets, K, k / ( K - 1 ) ), keys[ k ], 6 );
			expectClose( keyPositions( pa, pb, offsets, K, k ), keys[ k ], 6 );

		}

		for ( let k = 0; k + 1 < K; k ++ ) {

			const mid = keys[ k ].map( ( x, i ) => ( x + keys[ k + 1 ][ i ] ) / 2 );
			expectClose( evaluateKeyframePositions( pa, pb, offsets, K, ( k + 0.5 ) / ( K - 1 ) ), mid, 6 );

		}

		// a quarter into segment 2
		const q = keys[ 2 ].map( ( x, i ) => 0.75 * x + 0.25 * keys[ 3 ][ i ] );
		expectClose( evaluateKeyframePositions( pa, pb, offsets, K, 2.25 / ( K - 1 ) ), q, 6 );
		// half a turn: the straight line would pass through the centre; the keys keep the radius
		const half = evaluateKeyframePositions( pa, pb, offsets, K, 0.5 );
		expect( Math.hypot( half[ 0 ], half[ 1 ] ) ).toBeCloseTo( 1, 5 );

	} );

	it( 'gathers one key offset per vertex (zero at the ends), as the shader attributes get it', () => {

		const out = new Float32Array( 12 ).fill( 9 );
		gatherKeyOffset( offsets, K, 0, out );
		expect( Array.from( out ) ).toEqual( new Array( 12 ).fill( 0 ) );
		gatherKeyOffset( offsets, K, K - 1, out.fill( 9 ) );
		expect( Array.from( out ) ).toEqual( new Array( 12 ).fill( 0 ) );
		gatherKeyOffset( offsets, K, 2, out );
		for ( let v = 0; v < 4; v ++ ) for ( let c = 0; c < 3; c ++ ) expect( out[ 3 * v + c ] ).toBe( offsets[ v * 9 + 3 + c ] );

	} );

	it( 'turns vectors by rotation vectors (Rodrigues), angles over pi included', () => {

		expectClose( rotateByVector( 0, 0, Math.PI / 2, 1, 0, 0 ), [ 0, 1, 0 ], 12 );
		expectClose( rotateByVector( 0, 0, 3 * Math.PI / 2, 1, 0, 0 ), [ 0, - 1, 0 ], 12 );
		expectClose( rotateByVector( 0, 0, 0, 0.3, 0.4, 0.5 ), [ 0.3, 0.4, 0.5 ], 12 );
		const a = 2 * Math.PI / 3, w = 1 / Math.sqrt( 3 );
		expectClose( rotateByVector( a * w, a * w, a * w, 1, 0, 0 ), [ 0, 1, 0 ], 12 ); // the (1,1,1) axis cycles x -> y

	} );

	it( 'gives n_a at t = 0, n_b at t = 1, and the normal turned half way at t = 0.5', () => {

		expectClose( evaluateKeyframeNormals( na, nb, rotation, 0 ), na, 6 );
		expectClose( evaluateKeyframeNormals( na, nb, rotation, 1 ), nb, 6 );
		const half = evaluateKeyframeNormals( na, nb, rotation, 0.5 );
		const want = [ 0, 1, 2, 3 ].flatMap( ( v ) => turn( at( na, v ), Math.PI / 2, 0 ) );
		expectClose( half, want, 6 );
		for ( let v = 0; v < 4; v ++ ) expect( Math.hypot( ...at( half, v ) ) ).toBeCloseTo( 1, 6 );
		// no rotation: the blend, renormalized
		const plain = evaluateKeyframeNormals( new Float32Array( [ 1, 0, 0 ] ), new Float32Array( [ 0, 1, 0 ] ), null, 0.5 );
		expectClose( plain, [ Math.SQRT1_2, Math.SQRT1_2, 0 ], 6 );

	} );

	it( 'boxes the whole motion, keys included', () => {

		const box = keyframeMotionBox( pa, pb, offsets, K );
		const all = keys.flatMap( ( k ) => Array.from( k ) );
		for ( let c = 0; c < 3; c ++ ) {

			const values = all.filter( ( _, i ) => i % 3 === c );
			expect( box.min[ c ] ).toBeCloseTo( Math.min( ...values ), 5 );
			expect( box.max[ c ] ).toBeCloseTo( Math.max( ...values ), 5 );

		}

		// the keys bulge out of the box of the two ends: (2, 1) turned by 45 degrees is at y = 2.12
		expect( box.max[ 1 ] ).toBeCloseTo( 3 / Math.SQRT2, 5 );

	} );

	it( 'the shader does the same lerps', () => {

		expect( KEYFRAME_GLSL ).toContain( 'mix( p0, p3, t ) + mix( lo, hi, u )' );
		expect( KEYFRAME_GLSL ).toContain( 'v * c + cross( k, v ) * s + k * dot( k, v ) * ( 1.0 - c )' );

	} );

} );

describe( 'format 3 payloads', () => {

	it( 'round-trips through draco3d: metadata, attributes by name, keys at their times', async () => {

		const d = await decoded();
		expect( d.metadata ).toEqual( { generator: 'polymorph', polymorph_format: 3, keyframes: K, patch: 0 } );
		expect( payloadFormat( d ) ).toBe( 3 );
		const m = mapPayloadAttributes( d, 0 );
		expect( m.format ).toBe( 3 );
		expect( m.keyframes ).toBe( K );
		expect( Object.keys( m.attributes ).sort() ).toEqual( [ 'keyOffsets', 'normalA', 'normalB', 'position', 'positionB', 'rotation', 'vertexId' ] );
		expect( m.attributes.keyOffsets.itemSize ).toBe( 9 );
		const a = m.attributes;
		for ( let k = 0; k < K; k ++ ) expectClose( evaluateKeyframePositions( a.position.array, a.positionB.array, a.keyOffsets.array, K, k / ( K - 1 ) ), keys[ k ], 5 );
		expectClose( evaluateKeyframeNormals( a.normalA.array, a.normalB.array, a.rotation.array, 0 ), na, 5 );
		expectClose( evaluateKeyframeNormals( a.normalA.array, a.normalB.array, a.rotation.array, 1 ), nb, 5 );

	} );

	it( 'reads K = 2 (no key_offsets: the straight line) and finds K from key_offsets without metadata', async () => {

		const two = mapPayloadAttributes( await decoded( { keyframes: 2 } ), 1 );
		expect( two.keyframes ).toBe( 2 );
		expect( two.attributes.keyOffsets ).toBeUndefined();
		const mid = evaluateKeyframePositions( two.attributes.position.array, two.attributes.positionB.array, null, 2, 0.5 );
		expectClose( mid, pa.map( ( x, i ) => ( x + pb[ i ] ) / 2 ), 6 );
		const bare = await decoded( { metadata: null } );
		expect( bare.metadata ).toEqual( {} );
		const m = mapPayloadAttributes( bare, 2 );
		expect( [ m.format, m.keyframes ] ).toEqual( [ 3, K ] );

	} );

	it( 'names what is wrong: key_offsets of the wrong size, a missing count, a newer format', async () => {

		const wrong = await decoded( { metadata: { polymorph_format: 3, keyframes: 7 } } );
		expect( () => mapPayloadAttributes( wrong, 4 ) ).toThrow( /patch 4: key_offsets has 9 components per point, 7 keyframes need 15/ );
		const noCount = await decoded( { keyframes: 2, metadata: { polymorph_format: 3 } } );
		expect( () => mapPayloadAttributes( noCount, 4 ) ).toThrow( /patch 4 \(format 3\) has no keyframes count/ );
		const noOffsets = await decoded( { keyframes: 2, metadata: { polymorph_format: 3, keyframes: 4 } } );
		expect( () => mapPayloadAttributes( noOffsets, 4 ) ).toThrow( /patch 4 has no key_offsets attribute/ );
		const future = await decoded( { metadata: { polymorph_format: 4, keyframes: K } } );
		expect( () => mapPayloadAttributes( future, 4 ) ).toThrow( /payload format 4, which this page does not read/ );

	} );

	it( 'keeps the metadata on each patch of a batch', async () => {

		const d = await decoded( { extra: { patch_id: { array: new Uint32Array( [ 3, 3, 3, 3 ] ), itemSize: 1 } } } );
		const parts = splitPayloadByPatch( d, 3 );
		expect( parts.length ).toBe( 1 );
		expect( parts[ 0 ].decoded.metadata.keyframes ).toBe( K );
		expect( mapPayloadAttributes( parts[ 0 ].decoded, 3 ).format ).toBe( 3 );

	} );

} );

describe( 'MorphPatches with keyframed patches', () => {

	// What the vertex shader computes from the patch's attributes and uniforms.
	const drawn = ( entry ) => {

		const g = entry.mesh.geometry;
		const p0 = g.getAttribute( 'position' ).array, p3 = g.getAttribute( 'positionB' ).array;
		const lo = g.getAttribute( 'keyLo' ).array, hi = g.getAttribute( 'keyHi' ).array;
		const { uTime, uSegmentU } = entry.mesh.material.uniforms;
		const t = uTime.value, u = uSegmentU.value;
		return p0.map( ( x, i ) => ( 1 - t ) * x + t * p3[ i ] + ( 1 - u ) * lo[ i ] + u * hi[ i ] );

	};

	it( 'draws the keys: the segment offsets follow t forwards, backwards and by jumps; no easing', async () => {

		const morph = new MorphPatches();
		expect( morph.setPatch( 0, 1, await decoded() ) ).toBe( true );
		const entry = morph.patches.get( 0 );
		expect( entry.format ).toBe( 3 );
		expect( entry.mesh.material.isKeyframeMaterial ).toBe( true );
		expect( entry.mesh.material.defines.PM_NORMALS ).toBe( '' );
		expect( morph.keyframedCount ).toBe( 1 );
		// every eighth of the way forwards, then back, then jumps: what is drawn is the CPU evaluation
		const times = [ 0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1, 0.875, 0.6, 0.3, 0.05, 0.99, 0.01, 0.5 ];
		for ( const t of times ) {

			morph.setTime( t );
			expectClose( drawn( entry ), evaluateKeyframePositions( pa, pb, offsets, K, t ), 5 );

		}

		for ( let k = 0; k < K; k ++ ) {

			morph.setTime( k / ( K - 1 ) );
			expectClose( drawn( entry ), keys[ k ], 5 );
			expectClose( morph.positionsAt( k / ( K - 1 ) )[ 0 ].positions, keys[ k ], 5 );

		}

		// easing is baked into the keys: the page's easing does not change a keyframed patch
		morph.setEasing( { mode: 'smoothstep' } ).setTime( 0.3 );
		expectClose( drawn( entry ), evaluateKeyframePositions( pa, pb, offsets, K, 0.3 ), 5 );
		expectClose( morph.positionsAt( 0.3 )[ 0 ].positions, evaluateKeyframePositions( pa, pb, offsets, K, 0.3 ), 5 );
		// the camera frames the half-way shape too; the bounding sphere holds the whole motion
		const sphere = entry.mesh.geometry.boundingSphere;
		for ( const key of keys ) for ( let v = 0; v < 4; v ++ ) expect( sphere.distanceToPoint( new Vector3().fromArray( key, 3 * v ) ) ).toBeLessThanOrEqual( 1e-5 );
		expect( morph.fitSets().length ).toBe( 3 );
		// half way (key 2, a quarter turn) the square spans x -1 .. 0, y 1 .. 2
		const box = morph.boxAt( 0.5 );
		expect( [ box.min.x, box.max.x, box.min.y, box.max.y ].map( ( x ) => Math.round( 1e4 * x ) / 1e4 ) ).toEqual( [ - 1, 0, 1, 2 ] );

	} );

	it( 'a format-3 final frame replaces the format-2 preview of the patch; an older revision does not', async () => {

		const morph = new MorphPatches();
		const preview = await encodeMesh( faces, {
			position_a: { array: pa, itemSize: 3 },
			control_1_offset: { array: new Float32Array( 12 ), itemSize: 3 },
			control_2_offset: { array: new Float32Array( 12 ), itemSize: 3 },
			position_b: { array: pb, itemSize: 3 },
		}, { metadata: { polymorph_format: 2, patch: 0 } } );
		const draco = await decoderModule();
		morph.setPatch( 0, 0, decodeDraco( draco, preview, PAYLOAD_DECODE_REQUEST ) );
		expect( morph.patches.get( 0 ).format ).toBe( 2 );
		// the preview's straight line passes near the centre half way
		const straight = morph.positionsAt( 0.5 )[ 0 ].positions;
		expect( Math.hypot( straight[ 0 ], straight[ 1 ] ) ).toBeLessThan( 0.1 );
		morph.setTime( 0.5 );
		expect( morph.setPatch( 0, 1, await decoded() ) ).toBe( true );
		expect( morph.patches.get( 0 ).format ).toBe( 3 );
		expect( morph.children.length ).toBe( 1 );
		// it shows the current time at once
		expectClose( drawn( morph.patches.get( 0 ) ), keys[ 2 ], 5 );
		expect( morph.setPatch( 0, 0, decodeDraco( draco, preview, PAYLOAD_DECODE_REQUEST ) ) ).toBe( false );
		expect( morph.patches.get( 0 ).format ).toBe( 3 );
		// a later revision (a trajectory edit re-solved) replaces it again
		expect( morph.setPatch( 0, 2, await decoded() ) ).toBe( true );
		expect( morph.patches.get( 0 ).revision ).toBe( 2 );
		expect( [ morph.vertexCount, morph.faceCount ] ).toEqual( [ 4, 2 ] );

	} );

	it( 'draws a patch without normals flat', async () => {

		const morph = new MorphPatches();
		const bytes = await encodeMesh( faces, { position_a: { array: pa, itemSize: 3 }, position_b: { array: pb, itemSize: 3 }, key_offsets: { array: offsets, itemSize: 9 } }, { metadata: { polymorph_format: 3, keyframes: K } } );
		morph.setPatch( 5, 1, decodeDraco( await decoderModule(), bytes, PAYLOAD_DECODE_REQUEST ) );
		expect( morph.patches.get( 5 ).mesh.material.defines.PM_NORMALS ).toBeUndefined();
		expect( morph.patches.get( 5 ).mesh.geometry.getAttribute( 'normalA' ) ).toBeUndefined();

	} );

} );
