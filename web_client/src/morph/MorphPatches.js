// The merged mesh as it streams in: one three.js Mesh per patch, with the Bezier control points
// as vertex attributes and a MorphMaterial that evaluates the morph in the vertex shader.
// A patch that arrives again (a newer revision) replaces the old one.

import { Box3, BufferAttribute, BufferGeometry, Group, Mesh, Sphere, Vector3 } from 'three';
import { MorphMaterial } from './MorphMaterial.js';
import { patchColor } from '../view/SurfaceMesh.js';

const PREFIX = 'MorphPatches: ';

// Attribute names of the Draco patch payload (proto/stream-frames.md, "Draco patch payload"),
// read through Draco attribute metadata `name`, -> the shader's attribute names.
// Format 2 payloads carry the control points as offsets from the straight line
// (control_1_offset = P1 - (2 P0 + P3) / 3, control_2_offset = P2 - (P0 + 2 P3) / 3).
export const PAYLOAD_ATTRIBUTES = {
	position: [ 'position_a' ],
	control1Offset: [ 'control_1_offset' ],
	control2Offset: [ 'control_2_offset' ],
	control1: [ 'control_1' ],
	control2: [ 'control_2' ],
	positionB: [ 'position_b' ],
	timing: [ 'timing' ],
	vertexId: [ 'vertex_id' ],
};

/** The decode request for a payload: every named attribute, vertex_id as uint32. */
export const PAYLOAD_DECODE_REQUEST = { byMetadata: true, attributeTypes: { vertex_id: 'Uint32Array', patch_id: 'Uint32Array' } };

/**
 * A payload may hold several small patches (proto/stream-frames.md: a `patch_id` attribute per
 * point; the points of different patches are apart). Returns [ { patch, decoded } ], one per
 * patch, each shaped like a decode result; a payload without `patch_id` is one patch `patch`.
 */
export function splitPayloadByPatch( decoded, patch ) {

	const tag = decoded.attributes.find( ( a ) => a.name === 'patch_id' );
	if ( ! tag ) return [ { patch, decoded } ];
	const ids = tag.array;
	const n = ids.length;
	const local = new Int32Array( n );
	const groups = new Map(); // patch -> { points: [], faces: [] }
	for ( let v = 0; v < n; v ++ ) {

		let g = groups.get( ids[ v ] );
		if ( ! g ) groups.set( ids[ v ], g = { points: [], faces: [] } );
		local[ v ] = g.points.length;
		g.points.push( v );

	}

	const index = decoded.index;
	for ( let f = 0; f < index.length; f += 3 ) {

		const g = groups.get( ids[ index[ f ] ] );
		if ( ids[ index[ f + 1 ] ] !== ids[ index[ f ] ] || ids[ index[ f + 2 ] ] !== ids[ index[ f ] ] ) {

			throw new Error( PREFIX + 'face ' + ( f / 3 ) + ' of a batched payload joins points of different patches' );

		}

		g.faces.push( local[ index[ f ] ], local[ index[ f + 1 ] ], local[ index[ f + 2 ] ] );

	}

	return [ ...groups.entries() ].sort( ( a, b ) => a[ 0 ] - b[ 0 ] ).map( ( [ p, g ] ) => ( {
		patch: p,
		decoded: {
			index: new Uint32Array( g.faces ),
			vertexCount: g.points.length,
			faceCount: g.faces.length / 3,
			attributes: decoded.attributes.filter( ( a ) => a !== tag ).map( ( a ) => {

				const out = new a.array.constructor( g.points.length * a.itemSize );
				g.points.forEach( ( v, i ) => {

					for ( let c = 0; c < a.itemSize; c ++ ) out[ i * a.itemSize + c ] = a.array[ v * a.itemSize + c ];

				} );
				return { ...a, array: out };

			} ),
		},
	} ) );

}

/**
 * Maps a decode result's attributes to the shader's names. Returns
 * { index, attributes: { position, control1, control2, positionB, timing? } } or throws naming
 * what is missing.
 */
export function mapPayloadAttributes( decoded, patch = '?' ) {

	const byName = new Map( decoded.attributes.map( ( a ) => [ a.name, a ] ) );
	const out = {};
	for ( const [ target, names ] of Object.entries( PAYLOAD_ATTRIBUTES ) ) {

		const found = names.map( ( n ) => byName.get( n ) ).find( Boolean );
		if ( found ) out[ target ] = found;

	}

	// Absolute control points from their offsets (format 2) once both ends are known.
	for ( const [ key, offset, wa ] of [ [ 'control1', 'control1Offset', 2 / 3 ], [ 'control2', 'control2Offset', 1 / 3 ] ] ) {

		if ( out[ key ] || ! out[ offset ] || ! out.position || ! out.positionB ) continue;
		const o = out[ offset ].array, a = out.position.array, b = out.positionB.array;
		const c = new Float32Array( o.length );
		for ( let i = 0; i < c.length; i ++ ) c[ i ] = o[ i ] + wa * a[ i ] + ( 1 - wa ) * b[ i ];
		out[ key ] = { name: PAYLOAD_ATTRIBUTES[ key ][ 0 ], array: c, itemSize: 3 };

	}

	for ( const need of [ 'position', 'control1', 'control2', 'positionB' ] ) {

		if ( ! out[ need ] ) {

			throw new Error( PREFIX + 'patch ' + patch + ' has no ' + PAYLOAD_ATTRIBUTES[ need ][ 0 ] + ' attribute (got ' + [ ...byName.keys() ].join( ', ' ) + ')' );

		}

	}

	return { index: decoded.index, attributes: out };

}

export class MorphPatches extends Group {

	constructor() {

		super();
		this.patches = new Map(); // patch -> { mesh, revision }
		this.time = 0;
		this.easing = { mode: 'linear' };
		this.useTiming = true;
		this.vertexCount = 0;
		this.faceCount = 0;

	}

	/** Adds or replaces a patch from a decode result. Returns false for an older revision. */
	setPatch( patch, revision, decoded ) {

		const old = this.patches.get( patch );
		if ( old && old.revision > revision ) return false;
		const { index, attributes } = mapPayloadAttributes( decoded, patch );
		const g = new BufferGeometry();
		if ( index ) g.setIndex( new BufferAttribute( index, 1 ) );
		g.setAttribute( 'position', new BufferAttribute( attributes.position.array, 3 ) );
		g.setAttribute( 'control1', new BufferAttribute( attributes.control1.array, 3 ) );
		g.setAttribute( 'control2', new BufferAttribute( attributes.control2.array, 3 ) );
		g.setAttribute( 'positionB', new BufferAttribute( attributes.positionB.array, 3 ) );
		const n = attributes.position.array.length / 3;
		const timing = attributes.timing ? attributes.timing.array : new Float32Array( 2 * n ).map( ( _, i ) => ( i % 2 ? 1 : 0 ) );
		g.setAttribute( 'timing', new BufferAttribute( timing, 2 ) );
		// The bounding sphere must hold the whole motion, not only the A shape.
		g.boundingSphere = _motionBounds( attributes );
		// What the camera frames: the shape at A, at B and half way (curved paths bulge out).
		const p0 = attributes.position.array, p1 = attributes.control1.array, p2 = attributes.control2.array, p3 = attributes.positionB.array;
		const mid = new Float32Array( p0.length );
		for ( let i = 0; i < mid.length; i ++ ) mid[ i ] = ( p0[ i ] + 3 * p1[ i ] + 3 * p2[ i ] + p3[ i ] ) / 8;
		g.userData.fitPoints = [ p0, p3, mid ];
		const material = new MorphMaterial( { color: patchColor( patch ), time: this.time } ).setEasing( this.easing ).setUseTiming( this.useTiming && !! attributes.timing );
		const mesh = new Mesh( g, material );
		mesh.name = 'patch ' + patch;
		mesh.userData.patch = patch;
		if ( old ) this._removeMesh( old.mesh );
		this.add( mesh );
		this.patches.set( patch, { mesh, revision } );
		this._count();
		return true;

	}

	setTime( t ) {

		this.time = t;
		for ( const { mesh } of this.patches.values() ) mesh.material.setTime( t );
		return this;

	}

	setEasing( easing ) {

		this.easing = easing;
		for ( const { mesh } of this.patches.values() ) mesh.material.setEasing( easing );
		return this;

	}

	/** Flat xyz arrays of every patch at A, at B and half way: what a camera should frame. */
	fitSets() {

		const sets = [];
		for ( const { mesh } of this.patches.values() ) sets.push( ...mesh.geometry.userData.fitPoints );
		return sets;

	}

	/** Bounding sphere of the box around every patch at A, at B and half way. */
	bounds() {

		const box = new Box3();
		const v = new Vector3();
		for ( const a of this.fitSets() ) for ( let i = 0; i + 2 < a.length; i += 3 ) box.expandByPoint( v.set( a[ i ], a[ i + 1 ], a[ i + 2 ] ) );
		return box.isEmpty() ? new Sphere( new Vector3(), 1 ) : box.getBoundingSphere( new Sphere() );

	}

	clear() {

		for ( const { mesh } of this.patches.values() ) this._removeMesh( mesh );
		this.patches.clear();
		this._count();
		return this;

	}

	dispose() {

		this.clear();

	}

	_removeMesh( mesh ) {

		this.remove( mesh );
		mesh.geometry.dispose();
		mesh.material.dispose();

	}

	_count() {

		let v = 0, f = 0;
		for ( const { mesh } of this.patches.values() ) {

			v += mesh.geometry.getAttribute( 'position' ).count;
			f += mesh.geometry.index ? mesh.geometry.index.count / 3 : 0;

		}

		this.vertexCount = v;
		this.faceCount = f;

	}

}

function _motionBounds( attributes ) {

	const box = new Box3();
	const v = new Vector3();
	for ( const key of [ 'position', 'control1', 'control2', 'positionB' ] ) {

		const a = attributes[ key ].array;
		for ( let i = 0; i < a.length; i += 3 ) box.expandByPoint( v.set( a[ i ], a[ i + 1 ], a[ i + 2 ] ) );

	}

	return box.getBoundingSphere( new Sphere() );

}
