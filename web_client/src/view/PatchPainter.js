// Which patch each displayed face belongs to, computed from the routed chains of a decomposition
// answer (decomposition.schema.json). The display glb is Draco-compressed, which may reorder faces,
// so face_patch_a/b (indexed by the engine's face ids) cannot be used directly; the chains, given
// as welded vertex ids, can. Faces are flood-filled between chain edges; each region is matched to
// the patch with the same boundary (chain, direction) signature. Where routing refined the mesh
// (chain vertices with ids past the uploaded count), the faces those new vertices lie on are "cut":
// they stop the fill and take the patch of a neighbour afterwards.

import { Triangle, Vector3 } from 'three';

const PREFIX = 'PatchPainter: ';

/**
 * faces: Uint32Array (3 per face) of welded vertex ids in display order, counter-clockwise from
 * outside. positions: Float32Array by vertex id. decomposition: the server's answer. side: 'a'|'b'.
 * locateFace( point ) -> display face index nearest to a point (a BVH query), optional.
 * Returns { facePatch: Int32Array, regions, unmatched }.
 */
export function paintPatches( faces, positions, decomposition, side, { locateFace = null, eps = 1e-6 } = {} ) {

	const F = faces.length / 3;
	const V = positions.length / 3;
	const chains = decomposition.chains;
	const key = ( u, v ) => ( u < v ? u * V + v : v * V + u );
	// edge -> faces, vertex -> faces
	const edgeFaces = new Map();
	const vertexFaces = Array.from( { length: V }, () => [] );
	for ( let f = 0; f < F; f ++ ) {

		for ( let k = 0; k < 3; k ++ ) {

			const u = faces[ 3 * f + k ], v = faces[ 3 * f + ( k + 1 ) % 3 ];
			const e = key( u, v );
			const list = edgeFaces.get( e );
			if ( list ) list.push( f );
			else edgeFaces.set( e, [ f ] );
			vertexFaces[ u ].push( f );

		}

	}

	// Chain edges that are mesh edges: barriers; chain points off the mesh's vertices: cut faces.
	const barrier = new Map(); // edge key -> [ { chain, from, to } ]
	const cut = new Int32Array( F ).fill( - 1 ); // chain index that cuts the face, or -1
	const tri = new Triangle(), q = new Vector3(), p = new Vector3();
	const markCut = ( point, chain ) => {

		p.fromArray( point );
		let start = locateFace ? locateFace( p ) : _nearestFaceBrute( faces, positions, p );
		if ( start < 0 ) return;
		// every face within eps of the point: the located face and its vertex neighbours
		const near = new Set( [ start ] );
		for ( let k = 0; k < 3; k ++ ) for ( const g of vertexFaces[ faces[ 3 * start + k ] ] ) near.add( g );
		const scale = _faceScale( faces, positions, start );
		for ( const g of near ) {

			_triangle( tri, faces, positions, g );
			tri.closestPointToPoint( p, q );
			if ( q.distanceTo( p ) <= eps + 1e-3 * scale ) cut[ g ] = chain;

		}

	};

	chains.forEach( ( c, ci ) => {

		const path = c[ 'path_' + side ], points = c[ 'points_' + side ];
		if ( ! path || ! points ) throw new Error( PREFIX + 'chain ' + ci + ' has no path_' + side );
		for ( let k = 0; k + 1 < path.length; k ++ ) {

			const u = path[ k ], v = path[ k + 1 ];
			if ( u < V && v < V && edgeFaces.has( key( u, v ) ) ) {

				const e = key( u, v );
				if ( ! barrier.has( e ) ) barrier.set( e, [] );
				barrier.get( e ).push( { chain: ci, from: u, to: v } );

			} else {

				if ( u >= V ) markCut( points[ k ], ci );
				if ( v >= V ) markCut( points[ k + 1 ], ci );
				if ( u < V && v < V ) {

					// two old vertices joined by a new edge across a face: cut around the midpoint
					markCut( [ 0, 1, 2 ].map( ( d ) => 0.5 * ( points[ k ][ d ] + points[ k + 1 ][ d ] ) ), ci );

				}

			}

		}

	} );

	// Flood fill regions of uncut faces across non-barrier edges.
	const region = new Int32Array( F ).fill( - 1 );
	const regions = [];
	for ( let seed = 0; seed < F; seed ++ ) {

		if ( region[ seed ] >= 0 || cut[ seed ] >= 0 ) continue;
		const r = { id: regions.length, faces: 0, signature: new Set(), touchesCut: new Set() };
		regions.push( r );
		const stack = [ seed ];
		region[ seed ] = r.id;
		while ( stack.length ) {

			const f = stack.pop();
			r.faces ++;
			for ( let k = 0; k < 3; k ++ ) {

				const u = faces[ 3 * f + k ], v = faces[ 3 * f + ( k + 1 ) % 3 ];
				const e = key( u, v );
				const b = barrier.get( e );
				if ( b ) {

					// The face lies left of its directed edge u -> v; a patch that walks the chain
					// from -> to counter-clockwise lies left of it too: forward when to/from agree.
					for ( const s of b ) r.signature.add( s.chain + ( s.from === u && s.to === v ? 'f' : 'r' ) );
					continue;

				}

				for ( const g of edgeFaces.get( e ) ) {

					if ( g === f ) continue;
					if ( cut[ g ] >= 0 ) {

						r.touchesCut.add( cut[ g ] );
						continue;

					}

					if ( region[ g ] < 0 ) {

						region[ g ] = r.id;
						stack.push( g );

					}

				}

			}

		}

	}

	// Match regions to patches by boundary signature (Jaccard), then by face count.
	const patchSig = decomposition.patches.map( ( pt ) => new Set( pt.chains.map( ( c, k ) => c + ( pt.reversed && pt.reversed[ k ] ? 'r' : 'f' ) ) ) );
	const patchChains = decomposition.patches.map( ( pt ) => new Set( pt.chains ) );
	const regionPatch = regions.map( ( r ) => {

		let best = - 1, bestScore = - 1;
		const rc = new Set( [ ...[ ...r.signature ].map( ( s ) => parseInt( s, 10 ) ), ...r.touchesCut ] );
		decomposition.patches.forEach( ( pt, i ) => {

			const sig = patchSig[ i ];
			const inter = [ ...r.signature ].filter( ( s ) => sig.has( s ) ).length;
			const uni = new Set( [ ...r.signature, ...sig ] ).size || 1;
			const chainsInter = [ ...rc ].filter( ( c ) => patchChains[ i ].has( c ) ).length;
			const chainsUni = new Set( [ ...rc, ...patchChains[ i ] ] ).size || 1;
			const faceCount = pt[ 'faces_' + side ] || 0;
			const sizeScore = faceCount ? 1 - Math.min( 1, Math.abs( faceCount - r.faces ) / faceCount ) : 0;
			const score = 2 * inter / uni + chainsInter / chainsUni + 0.01 * sizeScore;
			if ( score > bestScore ) {

				bestScore = score;
				best = i;

			}

		} );
		return best;

	} );

	const facePatch = new Int32Array( F ).fill( - 1 );
	for ( let f = 0; f < F; f ++ ) if ( region[ f ] >= 0 ) facePatch[ f ] = regionPatch[ region[ f ] ];
	// Cut faces take the most common patch of their already-painted neighbours, growing inwards
	// one ring per pass (all of a pass reads the previous pass, so no face sees across a chain
	// through another cut face painted in the same pass).
	for ( let pass = 0; pass < 64; pass ++ ) {

		const next = facePatch.slice();
		let changed = false;
		for ( let f = 0; f < F; f ++ ) {

			if ( facePatch[ f ] >= 0 ) continue;
			const votes = new Map();
			for ( let k = 0; k < 3; k ++ ) {

				const e = key( faces[ 3 * f + k ], faces[ 3 * f + ( k + 1 ) % 3 ] );
				if ( barrier.has( e ) ) continue;
				for ( const g of edgeFaces.get( e ) ) {

					if ( g !== f && facePatch[ g ] >= 0 ) votes.set( facePatch[ g ], ( votes.get( facePatch[ g ] ) || 0 ) + 1 );

				}

			}

			let best = - 1, bestN = 0;
			for ( const [ patch, n ] of votes ) if ( n > bestN ) {

				bestN = n;
				best = patch;

			}

			if ( best >= 0 ) {

				next[ f ] = best;
				changed = true;

			}

		}

		facePatch.set( next );
		if ( ! changed ) break;

	}

	const used = new Set( regionPatch );
	const unmatched = decomposition.patches.map( ( _, i ) => i ).filter( ( i ) => ! used.has( i ) );
	return { facePatch, regions: regions.length, unmatched };

}

function _triangle( tri, faces, positions, f ) {

	tri.a.fromArray( positions, 3 * faces[ 3 * f ] );
	tri.b.fromArray( positions, 3 * faces[ 3 * f + 1 ] );
	tri.c.fromArray( positions, 3 * faces[ 3 * f + 2 ] );
	return tri;

}

function _faceScale( faces, positions, f ) {

	const tri = _triangle( new Triangle(), faces, positions, f );
	return Math.max( tri.a.distanceTo( tri.b ), tri.b.distanceTo( tri.c ), tri.c.distanceTo( tri.a ) );

}

function _nearestFaceBrute( faces, positions, p ) {

	const tri = new Triangle(), q = new Vector3();
	let best = - 1, bestD = Infinity;
	for ( let f = 0; f < faces.length / 3; f ++ ) {

		_triangle( tri, faces, positions, f );
		tri.closestPointToPoint( p, q );
		const d = q.distanceToSquared( p );
		if ( d < bestD ) {

			bestD = d;
			best = f;

		}

	}

	return best;

}
