import { describe, expect, it } from 'vitest';
import { paintPatches } from '../src/view/PatchPainter.js';

// An octahedron with every face split into 4 (18 vertices, 32 faces, counter-clockwise from
// outside). Its 12 original edges, 2 mesh edges each, are the chains; its 8 faces the patches.
function subdividedOctahedron() {

	const pos = [ [ 1, 0, 0 ], [ - 1, 0, 0 ], [ 0, 1, 0 ], [ 0, - 1, 0 ], [ 0, 0, 1 ], [ 0, 0, - 1 ] ];
	const coarse = [ [ 0, 2, 4 ], [ 2, 1, 4 ], [ 1, 3, 4 ], [ 3, 0, 4 ], [ 2, 0, 5 ], [ 1, 2, 5 ], [ 3, 1, 5 ], [ 0, 3, 5 ] ];
	const mid = new Map();
	const midpoint = ( u, v ) => {

		const k = Math.min( u, v ) + ',' + Math.max( u, v );
		if ( ! mid.has( k ) ) {

			const p = pos[ u ].map( ( x, d ) => ( x + pos[ v ][ d ] ) / 2 );
			const n = Math.hypot( ...p );
			pos.push( p.map( ( x ) => x / n ) );
			mid.set( k, pos.length - 1 );

		}

		return mid.get( k );

	};

	const faces = [], facePatch = [];
	coarse.forEach( ( [ a, b, c ], patch ) => {

		const ab = midpoint( a, b ), bc = midpoint( b, c ), ca = midpoint( c, a );
		faces.push( [ a, ab, ca ], [ ab, b, bc ], [ ca, bc, c ], [ ab, bc, ca ] );
		facePatch.push( patch, patch, patch, patch );

	} );
	const chainOf = new Map();
	const chains = [];
	const patches = coarse.map( ( tri ) => {

		const out = { chains: [], reversed: [], faces_a: 4, faces_b: 4 };
		for ( let k = 0; k < 3; k ++ ) {

			const u = tri[ k ], v = tri[ ( k + 1 ) % 3 ];
			const key = Math.min( u, v ) + ',' + Math.max( u, v );
			if ( ! chainOf.has( key ) ) {

				const from = Math.min( u, v ), to = Math.max( u, v ), m = midpoint( u, v );
				chains.push( { from, to, path_a: [ from, m, to ], path_b: [ from, m, to ], points_a: [ pos[ from ], pos[ m ], pos[ to ] ], points_b: [ pos[ from ], pos[ m ], pos[ to ] ], added: false } );
				chainOf.set( key, chains.length - 1 );

			}

			const ci = chainOf.get( key );
			out.chains.push( ci );
			out.reversed.push( chains[ ci ].from !== u );

		}

		return out;

	} );
	return { pos, faces, facePatch, decomposition: { patches, chains, features: [], face_patch_a: facePatch, face_patch_b: facePatch, genus: 0, warnings: [], ms: 0 } };

}

function shuffled( n, seed ) {

	const order = Array.from( { length: n }, ( _, i ) => i );
	let s = seed;
	for ( let i = n - 1; i > 0; i -- ) {

		s = ( s * 1103515245 + 12345 ) % 2147483648;
		const j = s % ( i + 1 );
		[ order[ i ], order[ j ] ] = [ order[ j ], order[ i ] ];

	}

	return order;

}

describe( 'PatchPainter', () => {

	it( 'recovers the 8 octahedron patches from the chains, whatever the face order', () => {

		const { pos, faces, facePatch, decomposition } = subdividedOctahedron();
		const positions = new Float32Array( pos.flat() );
		const order = shuffled( faces.length, 7 );
		// display order differs from the engine's and every vertex is rotated within its face
		const display = new Uint32Array( order.flatMap( ( f, i ) => {

			const [ a, b, c ] = faces[ f ];
			return i % 3 === 0 ? [ a, b, c ] : i % 3 === 1 ? [ b, c, a ] : [ c, a, b ];

		} ) );
		const out = paintPatches( display, positions, decomposition, 'a' );
		expect( out.regions ).toBe( 8 );
		expect( out.unmatched ).toEqual( [] );
		order.forEach( ( f, i ) => expect( out.facePatch[ i ] ).toBe( facePatch[ f ] ) );

	} );

	it( 'tells the two sides of one loop apart by direction', () => {

		// The equator loop 0-2-1-3 cuts the octahedron into two patches with the same chains.
		const { pos, faces } = subdividedOctahedron();
		const positions = new Float32Array( pos.flat() );
		const eq = [ [ 0, 2 ], [ 2, 1 ], [ 1, 3 ], [ 3, 0 ] ];
		const mids = { '0,2': null };
		const chains = eq.map( ( [ u, v ] ) => {

			// find the midpoint vertex shared by edges u-m and m-v
			const m = pos.findIndex( ( p, i ) => i >= 6 && Math.abs( p[ 0 ] - ( pos[ u ][ 0 ] + pos[ v ][ 0 ] ) / Math.SQRT2 ) < 1e-9 && Math.abs( p[ 1 ] - ( pos[ u ][ 1 ] + pos[ v ][ 1 ] ) / Math.SQRT2 ) < 1e-9 && Math.abs( p[ 2 ] ) < 1e-9 );
			mids[ u + ',' + v ] = m;
			return { from: u, to: v, path_a: [ u, m, v ], path_b: [ u, m, v ], points_a: [ pos[ u ], pos[ m ], pos[ v ] ], points_b: [ pos[ u ], pos[ m ], pos[ v ] ], added: false };

		} );
		// 0 -> 2 -> 1 -> 3 runs counter-clockwise seen from +z: the top (z > 0) walks it forward.
		const patches = [
			{ chains: [ 0, 1, 2, 3 ], reversed: [ true, true, true, true ], faces_a: 16, faces_b: 16 },
			{ chains: [ 0, 1, 2, 3 ], reversed: [ false, false, false, false ], faces_a: 16, faces_b: 16 },
		];
		const out = paintPatches( new Uint32Array( faces.flat() ), positions, { patches, chains }, 'a' );
		expect( out.regions ).toBe( 2 );
		faces.forEach( ( f, i ) => {

			const z = f.reduce( ( s, v ) => s + pos[ v ][ 2 ], 0 );
			expect( out.facePatch[ i ] ).toBe( z > 0 ? 1 : 0 );

		} );

	} );

	it( 'stops at chains through new vertices made by refinement', () => {

		const { pos, faces, facePatch, decomposition } = subdividedOctahedron();
		const positions = new Float32Array( pos.flat() );
		// Re-route chain 0 through a new vertex (id past the mesh) on the edge from its start to its midpoint.
		const c = decomposition.chains[ 0 ];
		const [ u, m, v ] = c.path_a;
		const w = pos[ u ].map( ( x, d ) => ( x + pos[ m ][ d ] ) / 2 );
		c.path_a = [ u, 1000, m, v ];
		c.points_a = [ pos[ u ], w, pos[ m ], pos[ v ] ];
		const out = paintPatches( new Uint32Array( faces.flat() ), positions, decomposition, 'a' );
		expect( out.regions ).toBe( 8 );
		facePatch.forEach( ( p, f ) => expect( out.facePatch[ f ] ).toBe( p ) );

	} );

} );
