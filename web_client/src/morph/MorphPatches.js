// The merged mesh as it streams in: one three.js Mesh per patch. Bezier patches (payload format 2)
// carry the control points as vertex attributes and a MorphMaterial evaluates the morph in the
// vertex shader; keyframed patches (format 3, what as-rigid-as-possible jobs stream as their final
// frames; keyframes.js) get a KeyframeMaterial and the offsets of the two keys around the current
// time. A patch that arrives again (a newer revision) replaces the old one, whatever its format.

import { Box3, BufferAttribute, BufferGeometry, Group, Mesh, Sphere, Vector3 } from 'three';
import { KeyframeMaterial, MorphMaterial } from './MorphMaterial.js';
import { bernstein3, localTime } from './bezier.js';
import { evaluateKeyframePositions, gatherKeyOffset, keyframeMotionBox, keyframeSegment } from './keyframes.js';
import { patchColor } from '../view/SurfaceMesh.js';

const PREFIX = 'MorphPatches: ';

// Attribute names of the Draco patch payload (proto/stream-frames.md, "Draco patch payload"),
// read through Draco attribute metadata `name`, -> the shader's attribute names.
// Format 2 payloads carry the control points as offsets from the straight line
// (control_1_offset = P1 - (2 P0 + P3) / 3, control_2_offset = P2 - (P0 + 2 P3) / 3).
// Format 3 payloads carry K keys instead (key_offsets, K - 2 inner keys) and a rotation vector.
export const PAYLOAD_ATTRIBUTES = {
	position: [ 'position_a' ],
	control1Offset: [ 'control_1_offset' ],
	control2Offset: [ 'control_2_offset' ],
	control1: [ 'control_1' ],
	control2: [ 'control_2' ],
	positionB: [ 'position_b' ],
	timing: [ 'timing' ],
	vertexId: [ 'vertex_id' ],
	keyOffsets: [ 'key_offsets' ],
	rotation: [ 'rotation' ],
	normalA: [ 'normal_a' ],
	normalB: [ 'normal_b' ],
};

/** The decode request for a payload: every named attribute, vertex_id as uint32. */
export const PAYLOAD_DECODE_REQUEST = { byMetadata: true, geometryMetadata: true, attributeTypes: { vertex_id: 'Uint32Array', patch_id: 'Uint32Array' } };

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
			metadata: decoded.metadata,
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
 * The payload format of a decode result: its geometry metadata `polymorph_format` when the decode
 * read it, else 3 when it has `key_offsets` (and no control points), else 2 (1 and 2 read alike).
 */
export function payloadFormat( decoded ) {

	const f = decoded.metadata && decoded.metadata.polymorph_format;
	if ( Number.isInteger( f ) ) return f;
	const names = new Set( decoded.attributes.map( ( a ) => a.name ) );
	return names.has( 'key_offsets' ) && ! names.has( 'control_1_offset' ) && ! names.has( 'control_1' ) ? 3 : 2;

}

/**
 * Maps a decode result's attributes to the shader's names. Returns, for formats 1 and 2,
 * { format: 2, index, attributes: { position, control1, control2, positionB, timing?, vertexId? } };
 * for format 3, { format: 3, keyframes: K, index, attributes: { position, positionB, keyOffsets?
 * (absent when K = 2), rotation?, normalA?, normalB?, vertexId? } }. Throws naming what is missing.
 */
export function mapPayloadAttributes( decoded, patch = '?' ) {

	const byName = new Map( decoded.attributes.map( ( a ) => [ a.name, a ] ) );
	const out = {};
	for ( const [ target, names ] of Object.entries( PAYLOAD_ATTRIBUTES ) ) {

		const found = names.map( ( n ) => byName.get( n ) ).find( Boolean );
		if ( found ) out[ target ] = found;

	}

	const format = payloadFormat( decoded );
	const missing = ( name ) => new Error( PREFIX + 'patch ' + patch + ' has no ' + name + ' attribute (got ' + [ ...byName.keys() ].join( ', ' ) + ')' );
	if ( format === 3 ) return _mapKeyframes( decoded, out, patch, missing );
	if ( format > 3 ) throw new Error( PREFIX + 'patch ' + patch + ' has payload format ' + format + ', which this page does not read (it reads 1, 2 and 3): reload the page' );

	// Absolute control points from their offsets (format 2) once both ends are known.
	for ( const [ key, offset, wa ] of [ [ 'control1', 'control1Offset', 2 / 3 ], [ 'control2', 'control2Offset', 1 / 3 ] ] ) {

		if ( out[ key ] || ! out[ offset ] || ! out.position || ! out.positionB ) continue;
		const o = out[ offset ].array, a = out.position.array, b = out.positionB.array;
		const c = new Float32Array( o.length );
		for ( let i = 0; i < c.length; i ++ ) c[ i ] = o[ i ] + wa * a[ i ] + ( 1 - wa ) * b[ i ];
		out[ key ] = { name: PAYLOAD_ATTRIBUTES[ key ][ 0 ], array: c, itemSize: 3 };

	}

	for ( const need of [ 'position', 'control1', 'control2', 'positionB' ] ) if ( ! out[ need ] ) throw missing( PAYLOAD_ATTRIBUTES[ need ][ 0 ] );
	const attributes = {};
	for ( const k of [ 'position', 'control1', 'control2', 'positionB', 'timing', 'vertexId' ] ) if ( out[ k ] ) attributes[ k ] = out[ k ];
	return { format: 2, index: decoded.index, attributes };

}

function _mapKeyframes( decoded, out, patch, missing ) {

	for ( const need of [ 'position', 'positionB' ] ) if ( ! out[ need ] ) throw missing( PAYLOAD_ATTRIBUTES[ need ][ 0 ] );
	const meta = decoded.metadata || {};
	let keyframes = meta.keyframes;
	if ( keyframes === undefined && out.keyOffsets ) keyframes = out.keyOffsets.itemSize / 3 + 2;
	if ( ! Number.isInteger( keyframes ) || keyframes < 2 ) {

		throw new Error( PREFIX + 'patch ' + patch + ' (format 3) has ' + ( keyframes === undefined ? 'no keyframes count in its metadata' : 'keyframes = ' + keyframes + ', not an integer >= 2' ) );

	}

	if ( keyframes > 2 ) {

		if ( ! out.keyOffsets ) throw missing( 'key_offsets' );
		if ( out.keyOffsets.itemSize !== 3 * ( keyframes - 2 ) ) {

			throw new Error( PREFIX + 'patch ' + patch + ': key_offsets has ' + out.keyOffsets.itemSize + ' components per point, ' + keyframes + ' keyframes need ' + 3 * ( keyframes - 2 ) );

		}

	}

	const attributes = { position: out.position, positionB: out.positionB };
	if ( keyframes > 2 ) attributes.keyOffsets = out.keyOffsets;
	for ( const k of [ 'rotation', 'normalA', 'normalB', 'vertexId' ] ) if ( out[ k ] ) attributes[ k ] = out[ k ];
	return { format: 3, keyframes, index: decoded.index, attributes };

}

export class MorphPatches extends Group {

	constructor() {

		super();
		this.patches = new Map(); // patch -> { mesh, revision, format, keys? }
		this.time = 0;
		this.easing = { mode: 'linear' };
		this.useTiming = true;
		this.vertexCount = 0;
		this.faceCount = 0;

	}

	/** How many patches are keyframed (format 3). */
	get keyframedCount() {

		let n = 0;
		for ( const p of this.patches.values() ) if ( p.format === 3 ) n ++;
		return n;

	}

	/** Adds or replaces a patch from a decode result. Returns false for an older revision. */
	setPatch( patch, revision, decoded ) {

		const old = this.patches.get( patch );
		if ( old && old.revision > revision ) return false;
		const mapped = mapPayloadAttributes( decoded, patch );
		const entry = mapped.format === 3 ? this._keyframePatch( patch, mapped ) : this._bezierPatch( patch, mapped );
		entry.revision = revision;
		entry.mesh.name = 'patch ' + patch;
		entry.mesh.userData.patch = patch;
		if ( old ) this._removeMesh( old.mesh );
		this.add( entry.mesh );
		this.patches.set( patch, entry );
		if ( entry.format === 3 ) this._setKeyframeTime( entry, this.time );
		this._count();
		return true;

	}

	_bezierPatch( patch, { index, attributes } ) {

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
		return { mesh: new Mesh( g, material ), format: 2, hasTiming: !! attributes.timing };

	}

	_keyframePatch( patch, { index, keyframes, attributes } ) {

		const g = new BufferGeometry();
		if ( index ) g.setIndex( new BufferAttribute( index, 1 ) );
		const p0 = attributes.position.array, p3 = attributes.positionB.array;
		const offsets = attributes.keyOffsets ? attributes.keyOffsets.array : null;
		g.setAttribute( 'position', new BufferAttribute( p0, 3 ) );
		g.setAttribute( 'positionB', new BufferAttribute( p3, 3 ) );
		g.setAttribute( 'keyLo', new BufferAttribute( new Float32Array( p0.length ), 3 ) );
		g.setAttribute( 'keyHi', new BufferAttribute( new Float32Array( p0.length ), 3 ) );
		const normals = !! ( attributes.normalA && attributes.normalB );
		if ( normals ) {

			g.setAttribute( 'normalA', new BufferAttribute( attributes.normalA.array, 3 ) );
			g.setAttribute( 'normalB', new BufferAttribute( attributes.normalB.array, 3 ) );
			g.setAttribute( 'rotation', new BufferAttribute( attributes.rotation ? attributes.rotation.array : new Float32Array( p0.length ), 3 ) );

		}

		const box = keyframeMotionBox( p0, p3, offsets, keyframes );
		g.boundingSphere = new Box3( new Vector3().fromArray( box.min ), new Vector3().fromArray( box.max ) ).getBoundingSphere( new Sphere() );
		g.userData.fitPoints = [ p0, p3, evaluateKeyframePositions( p0, p3, offsets, keyframes, 0.5 ) ];
		const material = new KeyframeMaterial( { color: patchColor( patch ), normals } );
		return { mesh: new Mesh( g, material ), format: 3, keys: { keyframes, offsets, segment: - 1 } };

	}

	/** Shows keyframed patch `entry` at time t: the offsets of the keys around t, t and u to the shader. */
	_setKeyframeTime( entry, t ) {

		const keys = entry.keys;
		const { k, u } = keyframeSegment( t, keys.keyframes );
		const g = entry.mesh.geometry;
		if ( k !== keys.segment ) {

			let lo = g.getAttribute( 'keyLo' ), hi = g.getAttribute( 'keyHi' );
			if ( k === keys.segment + 1 ) {

				// One segment on (playing forwards): the old upper key is the new lower one.
				[ lo, hi ] = [ hi, lo ];
				g.setAttribute( 'keyLo', lo );
				g.setAttribute( 'keyHi', hi );

			} else {

				gatherKeyOffset( keys.offsets, keys.keyframes, k, lo.array );
				lo.needsUpdate = true;

			}

			gatherKeyOffset( keys.offsets, keys.keyframes, k + 1, hi.array );
			hi.needsUpdate = true;
			keys.segment = k;

		}

		entry.mesh.material.setTime( t <= 0 ? 0 : t >= 1 ? 1 : t, u );

	}

	setTime( t ) {

		this.time = t;
		for ( const entry of this.patches.values() ) {

			if ( entry.format === 3 ) this._setKeyframeTime( entry, t );
			else entry.mesh.material.setTime( t );

		}

		return this;

	}

	setEasing( easing ) {

		this.easing = easing;
		for ( const { mesh } of this.patches.values() ) mesh.material.setEasing( easing );
		return this;

	}

	/**
	 * Every patch's vertex positions at morph time t, on the CPU by the shaders' formulas (Bezier
	 * with timing and easing, or keyframes): [ { patch, positions } ].
	 */
	positionsAt( t ) {

		const out = [];
		for ( const [ patch, entry ] of this.patches ) {

			const g = entry.mesh.geometry;
			const p0 = g.getAttribute( 'position' ).array, p3 = g.getAttribute( 'positionB' ).array;
			if ( entry.format === 3 ) {

				out.push( { patch, positions: evaluateKeyframePositions( p0, p3, entry.keys.offsets, entry.keys.keyframes, t ) } );
				continue;

			}

			const p1 = g.getAttribute( 'control1' ).array, p2 = g.getAttribute( 'control2' ).array, timing = g.getAttribute( 'timing' ).array;
			const useTiming = this.useTiming && entry.hasTiming;
			const positions = new Float32Array( p0.length );
			for ( let v = 0; v < p0.length / 3; v ++ ) {

				const w = bernstein3( useTiming ? localTime( t, timing[ 2 * v ], timing[ 2 * v + 1 ], this.easing ) : localTime( t, 0, 1, this.easing ) );
				for ( let c = 0; c < 3; c ++ ) {

					const i = 3 * v + c;
					positions[ i ] = w[ 0 ] * p0[ i ] + w[ 1 ] * p1[ i ] + w[ 2 ] * p2[ i ] + w[ 3 ] * p3[ i ];

				}

			}

			out.push( { patch, positions } );

		}

		return out;

	}

	/** The box around the merged mesh at morph time t (what is drawn then). */
	boxAt( t ) {

		const box = new Box3();
		const v = new Vector3();
		for ( const { positions } of this.positionsAt( t ) ) for ( let i = 0; i < positions.length; i += 3 ) box.expandByPoint( v.set( positions[ i ], positions[ i + 1 ], positions[ i + 2 ] ) );
		return box;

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
